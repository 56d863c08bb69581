"""``python -m compare`` runs the ``coordinon`` command (analyze, report, render, ...)."""

from hardpack.cli import main

raise SystemExit(main())
