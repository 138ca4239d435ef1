"""``python -m mrfob_tools.analyze BAG``: the ``analyze`` command."""

from __future__ import annotations

import sys

from .cli import main

sys.exit(main())
