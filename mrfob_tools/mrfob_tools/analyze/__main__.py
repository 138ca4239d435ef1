"""``python -m mrfob_tools.analyze BAG``: the ``analyze`` command."""

import sys

from .cli import main

sys.exit(main())
