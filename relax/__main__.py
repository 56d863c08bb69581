"""``python -m relax scenes/rcp-line.toml --mu 0,0.001,0.01,0.1,1,10`` runs the per-μ series."""

from .cli import main

raise SystemExit(main())
