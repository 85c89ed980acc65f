"""``python -m aavsim`` runs the ``aavsim`` command line."""

from __future__ import annotations

from aavsim.cli import main

raise SystemExit(main())
