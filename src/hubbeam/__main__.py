"""``python -m hubbeam``: the command line."""

from .cli import main

raise SystemExit(main())
