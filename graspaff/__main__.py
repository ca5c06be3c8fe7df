"""``python -m graspaff``: the command line of :mod:`graspaff.pipeline.cli`."""

import sys

from graspaff.pipeline.cli import main

sys.exit(main())
