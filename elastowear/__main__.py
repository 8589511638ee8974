"""``python -m elastowear``: the ``elastowear`` command line."""

import sys

from elastowear.cli import main

sys.exit(main())
