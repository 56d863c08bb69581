"""compare: analysis of packings and the theory of random packings (Song, Wang, Makse)."""
