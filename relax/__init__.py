"""relax: frictional soft-sphere (Hertz–Mindlin + Coulomb) relaxation driven by scene files."""
