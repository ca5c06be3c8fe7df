"""``python -m graspaff``: the command line of :mod:`graspaff.cli`."""

import sys

from graspaff.cli import main

sys.exit(main())
