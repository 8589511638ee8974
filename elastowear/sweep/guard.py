"""A worker-side check that a sweep's workers never touch the client's output directory.

When results travel to the client (:mod:`elastowear.sweep.transfer`), nothing a worker does should open a
path under the client's ``--out``: on a cluster whose workers do not share the client's disk such a path
does not exist there (or is another machine's). Setting :data:`CLIENT_OUT_ENV` in a worker's environment
to the client's output directory makes every sweep task on that worker install an audit hook
(:func:`sys.addaudithook`, PEP 578) that refuses ``open`` and the other file-system calls listed in
:data:`EVENTS` on any path under it, raising :class:`ForbiddenPathError`; the task then fails even if the
code that made the call handled the error (:func:`check`). The tests of the cluster path set it; it is
also a way to prove a deployment's workers are independent of the client's disk.
"""

from __future__ import annotations

import os
import sys
from typing import Any

#: Environment variable of a worker: the client's output directory (absolute), which no task may open.
CLIENT_OUT_ENV = "ELASTOWEAR_SWEEP_CLIENT_OUT"
#: Audit events (PEP 578) checked, with the positions of their path arguments.
EVENTS: dict[str, tuple[int, ...]] = {
    "open": (0,), "os.mkdir": (0,), "os.rename": (0, 1), "os.replace": (0, 1), "os.remove": (0,),
    "os.rmdir": (0,), "os.listdir": (0,), "os.scandir": (0,), "os.chmod": (0,), "os.symlink": (0, 1),
    "os.link": (0, 1), "os.truncate": (0,), "os.utime": (0,), "shutil.rmtree": (0,),
    "shutil.copyfile": (0, 1),
}

_installed: list[str] = []
#: Set in the process that runs the sweep (:func:`mark_client`): its own tasks (``--in-process``) are
#: the client writing its output, never refused.
_client: list[bool] = []
#: Paths under the forbidden directory that tasks of this process tried to use (cleared by :func:`check`).
violations: list[str] = []


class ForbiddenPathError(PermissionError):
    """A sweep task on a worker used a path under the client's output directory (:data:`CLIENT_OUT_ENV`)."""


def _under(path: Any, root: str) -> str | None:
    """``path`` made absolute if it is ``root`` or inside it, else None (file descriptors pass)."""
    if isinstance(path, int) or path is None:
        return None
    try:
        text = os.path.abspath(os.fsdecode(path))
    except (TypeError, ValueError):
        return None
    return text if text == root or text.startswith(root + os.sep) else None


def _hook(event: str, args: tuple[Any, ...]) -> None:
    where = EVENTS.get(event)
    if where is None or not _installed:
        return
    for i in where:
        if i < len(args):
            bad = _under(args[i], _installed[0])
            if bad is not None:
                violations.append(bad)
                raise ForbiddenPathError(f"{event} {bad!r}: a sweep worker used a path under the client's "
                                         f"output directory {_installed[0]!r} ({CLIENT_OUT_ENV}); results "
                                         "travel to the client, which writes them")


def mark_client() -> None:
    """Mark this process as the sweep's client: :func:`install` does nothing here."""
    _client.append(True)


def install() -> None:
    """Install the audit hook if :data:`CLIENT_OUT_ENV` is set in this process's environment and it is not
    the client (once per process; an audit hook cannot be removed, so a changed value takes the place of
    the old one)."""
    root = os.environ.get(CLIENT_OUT_ENV)
    if not root or _client:
        return
    root = os.path.abspath(root)
    if not _installed:
        _installed.append(root)
        sys.addaudithook(_hook)
    else:
        _installed[0] = root


def check() -> None:
    """Raise :class:`ForbiddenPathError` if a task of this process used a forbidden path since the last
    call (an error that the code making the call caught and handled still fails the task)."""
    if violations:
        bad = list(violations)
        violations.clear()
        raise ForbiddenPathError(f"a sweep worker used {len(bad)} path(s) under the client's output "
                                 f"directory {_installed[0]!r} ({CLIENT_OUT_ENV}), the first {bad[0]!r}")
