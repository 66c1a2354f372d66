"""``python -m ftsmc``: the same command line as the ``ftsmc`` console script."""

from ftsmc.app.cli import main

raise SystemExit(main())
