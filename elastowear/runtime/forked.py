"""Independent jobs shared between this process and forked copies of it (POSIX ``os.fork``).

For output work that this process has already warmed up (imports, fonts, caches): a forked child starts
with all of it, so ``k`` processes draw ``k`` shares of the jobs at once, where a fresh process would
first pay the start-up again (the first matplotlib plot of a process: 1.0-1.8 s). :func:`map_forked` is
used by :func:`elastowear.sweep.table.write_outputs` for a sweep's family plots after its cluster has
closed.

Safety. A child runs only the job function and writes its JSON results to a pipe, then leaves by
``os._exit`` (no atexit handlers, no flush of inherited buffers). The process may hold idle helper
threads when it forks (after a sweep: tqdm's monitor and Dask's offload worker, both waiting); a child
never uses what they guard. Should a child still fail, crash or hang, this process does its share itself:
the result is the same, only later. A child is given :data:`CHILD_TIMEOUT` seconds after this process has
finished its own share, then killed; ``lost(pid)`` lets the caller clean up after a killed child.
"""

from __future__ import annotations

import json
import os
import select
import signal
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

#: Seconds a child may still take after this process has finished its own share.
CHILD_TIMEOUT = 60.0


def shares(weights: Sequence[float], processes: int) -> list[list[int]]:
    """Job indices in ``processes`` groups of nearly equal total weight (longest first to the lightest
    group); group 0 is this process's. Empty groups are dropped."""
    groups: list[list[int]] = [[] for _ in range(max(1, processes))]
    load = [0.0] * len(groups)
    for i in sorted(range(len(weights)), key=lambda i: -weights[i]):
        g = min(range(len(groups)), key=lambda k: load[k])
        groups[g].append(i)
        load[g] += weights[i]
    return [sorted(g) for g in groups if g]


def can_fork() -> bool:
    """Whether this platform forks (POSIX)."""
    return hasattr(os, "fork")


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity where the platform has one)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def map_forked(fn: Callable[[Any], Any], items: Sequence[Any], processes: int,
               weights: Sequence[float] | None = None, lost: Callable[[int], None] | None = None
               ) -> list[Any]:
    """``[fn(x) for x in items]``, computed in up to ``processes`` processes: this one and forked children
    (shares by ``weights``, default equal: :func:`shares`). ``fn`` must return JSON values and handle its
    own errors (a child's exception only makes this process redo the child's share). Serial when
    ``processes`` < 2, for fewer than two items, or where there is no fork."""
    if processes < 2 or len(items) < 2 or not can_fork():
        return [fn(x) for x in items]
    groups = shares(list(weights) if weights is not None else [1.0] * len(items), processes)
    results: list[Any] = [None] * len(items)
    children = []
    try:
        for group in groups[1:]:
            children.append((_fork(fn, [items[i] for i in group]), group))
        for i in groups[0]:
            results[i] = fn(items[i])
        deadline = time.monotonic() + CHILD_TIMEOUT
        while children:
            (pid, fd), group = children.pop(0)
            got = _collect(pid, fd, deadline, lost)
            if got is None or len(got) != len(group):  # the child failed: its share is done here
                got = [fn(items[i]) for i in group]
            for i, value in zip(group, got, strict=True):
                results[i] = value
    finally:
        for (pid, fd), _ in children:  # interrupted: stop the children still running
            _stop(pid, fd, lost)
    return results


def _fork(fn: Callable[[Any], Any], share: list[Any]) -> tuple[int, int]:
    """A child computing ``share``; returns its pid and the read end of its result pipe."""
    r, w = os.pipe()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    with warnings.catch_warnings():  # Python >= 3.12 warns of forking with threads (see the module doc)
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the child: compute, report, leave without running anything of the parent's
        code = 1
        try:
            os.close(r)
            data = json.dumps([fn(x) for x in share]).encode()
            with os.fdopen(w, "wb") as fh:
                fh.write(data)
            code = 0
        finally:
            os._exit(code)
    os.close(w)
    return pid, r


def _collect(pid: int, fd: int, deadline: float, lost: Callable[[int], None] | None) -> list[Any] | None:
    """The child's results, or None if it failed or missed the deadline (then it is killed; so it is when
    this process is interrupted meanwhile)."""
    chunks = []
    try:
        while True:
            wait = deadline - time.monotonic()
            if wait <= 0 or not select.select([fd], [], [], wait)[0]:
                raise TimeoutError
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
    except BaseException as exc:
        _stop(pid, None, lost)
        if isinstance(exc, TimeoutError):
            return None
        raise
    finally:
        os.close(fd)
    _, status = os.waitpid(pid, 0)
    if not os.WIFEXITED(status) or os.WEXITSTATUS(status) != 0:
        return None
    try:
        return json.loads(b"".join(chunks))
    except ValueError:
        return None


def _stop(pid: int, fd: int | None, lost: Callable[[int], None] | None) -> None:
    """Kill a child and reap it (``fd``: its pipe, closed here if given)."""
    if fd is not None:
        os.close(fd)
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    os.waitpid(pid, 0)
    if lost is not None:
        lost(pid)
