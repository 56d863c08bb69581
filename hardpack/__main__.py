"""``python -m hardpack`` is the ``coordinon`` command."""

from .cli import main

raise SystemExit(main())
