"""``python -m elastowear``: the ``elastowear`` command line."""

from elastowear.cli import console

console()
