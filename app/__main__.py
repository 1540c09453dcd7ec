"""``python -m app`` starts the server (same as the ``robot-dynamics-lab`` command)."""

from app.cli import main

raise SystemExit(main())
