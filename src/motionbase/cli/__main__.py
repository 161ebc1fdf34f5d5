"""``python -m motionbase.cli``: the same as the ``motionbase`` command."""

from . import main

raise SystemExit(main())
