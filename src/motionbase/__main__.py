"""``python -m motionbase``: the same as the ``motionbase`` command."""

from .cli import main

raise SystemExit(main())
