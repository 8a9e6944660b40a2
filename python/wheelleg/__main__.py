"""``python -m wheelleg``: the command-line front door (see ``wheelleg.cli``)."""

from wheelleg.cli import main

raise SystemExit(main())
