"""``python -m wear``: the ``elastowear`` command line."""

import sys

from wear.cli import main

sys.exit(main())
