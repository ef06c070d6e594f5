"""``python -m wormfield``: the command line, as the ``wormfield`` script."""

import sys

from .cli import main

sys.exit(main())
