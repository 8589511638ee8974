"""Command-line option parsing with the project's one error path: a bad option or argument is one line
on stderr, ``elastowear: <command>: <problem> (see elastowear <command> --help)``, and exit status 2
(argparse's default prints the whole usage block first)."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn


class OptionParser(argparse.ArgumentParser):
    """:class:`argparse.ArgumentParser` whose errors are one ``elastowear:`` line (exit 2); subparsers
    made by :meth:`add_subparsers` are of this class too."""

    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix("elastowear").strip()
        where = f"{command}: " if command else ""
        sys.stderr.write(f"elastowear: {where}{message} (see {self.prog} --help)\n")
        raise SystemExit(2)
