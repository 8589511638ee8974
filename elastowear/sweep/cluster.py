"""An existing Dask cluster for ``elastowear sweep``: its address, the connection, a lost scheduler.

``--scheduler ADDRESS`` takes ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (``HOST:PORT`` alone is tcp, as
for Dask; ``inproc://...`` is the address of a cluster inside this process). ``--scheduler-file PATH``
reads the address from the JSON file that ``dask scheduler --scheduler-file PATH`` writes (a file on a
shared file system is how batch jobs find their scheduler). Both are checked before anything is computed:
an address that is not one, a missing or unreadable scheduler file, or ``tls://`` without the client's
certificates in Dask's configuration (``distributed.comm.tls.ca-file``, ``distributed.comm.tls.client.cert``
and ``.key``, e.g. ``DASK_DISTRIBUTED__COMM__TLS__CA_FILE``) are bad input (:class:`SceneError`, exit
status 2).

A scheduler that does not answer within :data:`CONNECT_TIMEOUT` seconds, or whose connection is lost while
the cases run, is a :class:`SchedulerError` (exit status 1): the cases finished until then are kept on the
client, so the same command resumes once a scheduler runs again.
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from elastowear.scene import SceneError

#: Seconds to wait for a scheduler to answer (the first connection, and closing the client).
CONNECT_TIMEOUT = 10
#: Address schemes ``--scheduler`` takes: Dask's TCP and TLS transports, and its in-process one.
SCHEMES = ("tcp", "tls", "inproc")
#: What a TCP or TLS address looks like (HOST: a name, an IPv4 address or a bracketed IPv6 address).
_HOST_PORT = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9]([A-Za-z0-9.\-_]*[A-Za-z0-9])?):([0-9]{1,5})$")
ALLOWED = "allowed: tcp://HOST:PORT or tls://HOST:PORT (e.g. tcp://node17:8786), or --scheduler-file PATH"


class SchedulerError(RuntimeError):
    """The scheduler of ``--scheduler`` / ``--scheduler-file`` did not answer or was lost (exit status 1).
    The message names the option and the address."""


def check_address(address: str, option: str = "--scheduler") -> str:
    """``address`` as Dask takes it (``HOST:PORT`` -> ``tcp://HOST:PORT``); :class:`SceneError` naming
    ``option`` if it is not a tcp, tls or inproc address with a host and a port in [1, 65535]."""
    text = address.strip()
    if "://" not in text:
        text = f"tcp://{text}"
    scheme = text.split("://", 1)[0].lower()
    if scheme not in SCHEMES:
        raise SceneError(f"{option} {address!r}: the scheme {scheme!r} is not a Dask transport; {ALLOWED}")
    rest = text.split("://", 1)[1]
    if scheme == "inproc":
        if not rest:
            raise SceneError(f"{option} {address!r}: an inproc address without a name; {ALLOWED}")
        return text
    match = _HOST_PORT.match(rest)
    if match is None or not 1 <= int(match.group(3)) <= 65535:
        raise SceneError(f"{option} {address!r}: not a scheduler address; {ALLOWED}")
    if scheme == "tls":
        _check_tls(address, option)
    return f"{scheme}://{rest}"


def _check_tls(address: str, option: str) -> None:
    """A tls:// address needs the client's CA file, certificate and key in Dask's configuration."""
    import dask

    missing = [key for key in ("distributed.comm.tls.ca-file", "distributed.comm.tls.client.cert")
               if not dask.config.get(key, None)]
    if missing:
        raise SceneError(f"{option} {address!r}: a TLS scheduler needs the client's certificates in "
                         f"Dask's configuration; not set: {', '.join(missing)} (e.g. the environment "
                         "variables DASK_DISTRIBUTED__COMM__TLS__CA_FILE, "
                         "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT and "
                         "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY)")


def read_scheduler_file(path: str | Path) -> str:
    """The checked address in a scheduler file (``dask scheduler --scheduler-file PATH`` writes JSON with
    ``address``); :class:`SceneError` naming ``--scheduler-file`` if it is missing or not such a file."""
    shown = f"--scheduler-file {str(path)!r}"
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{shown}: cannot read it ({exc.strerror or type(exc).__name__}); allowed: the file "
                         "that `dask scheduler --scheduler-file PATH` writes") from None
    try:
        data = json.loads(text)
    except ValueError:
        data = None
    if not isinstance(data, dict) or not isinstance(data.get("address"), str):
        raise SceneError(f"{shown}: not a Dask scheduler file (JSON with an \"address\"); allowed: the file "
                         "that `dask scheduler --scheduler-file PATH` writes")
    return check_address(data["address"], f"{shown}: address")


def scheduler_address(scheduler: str | None, scheduler_file: str | None) -> str | None:
    """The address of ``--scheduler`` or ``--scheduler-file`` (at most one given), checked; None if
    neither."""
    if scheduler is not None and scheduler_file is not None:
        raise SceneError(f"--scheduler {scheduler!r} and --scheduler-file {scheduler_file!r}: allowed: one "
                         "of them")
    if scheduler_file is not None:
        return read_scheduler_file(scheduler_file)
    return None if scheduler is None else check_address(scheduler)


#: Loggers of the Dask client silenced while a sweep holds its connection (see :func:`connected`).
QUIET_LOGGERS = ("distributed.client", "distributed.comm", "distributed.core", "distributed.batched")


@contextmanager
def connected(address: str, timeout: float | None = None) -> Iterator[Any]:
    """A ``distributed.Client`` of the scheduler at ``address`` (checked: :func:`check_address`), closed on
    exit within ``timeout`` (default :data:`CONNECT_TIMEOUT`) seconds; :class:`SchedulerError` if it does
    not answer within that time."""
    from distributed import Client

    wait = CONNECT_TIMEOUT if timeout is None else timeout
    try:
        client = Client(address, timeout=wait, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(f"--scheduler {address!r}: no scheduler answered within {wait:g} s ({exc}); "
                             "start one (`dask scheduler`) or check the address") from None
    # a lost scheduler is reported once, by the command (SchedulerError): distributed's own reconnection
    # attempts would log a traceback per try
    quiet = [logging.getLogger(name) for name in QUIET_LOGGERS]
    levels = [lg.level for lg in quiet]
    for lg in quiet:
        lg.setLevel(logging.CRITICAL)
    try:
        yield client
    finally:
        try:
            client.close(timeout=wait)
        except Exception:  # a lost scheduler: the connection is gone already, nothing is left to release
            pass
        for lg, level in zip(quiet, levels, strict=True):
            lg.setLevel(level)


def lost(client: Any, exc: BaseException) -> bool:
    """Whether ``exc``, raised by a future's ``result()``, means the client lost its scheduler (its
    futures are then cancelled) rather than that one task failed."""
    from distributed.client import FutureCancelledError

    if isinstance(exc, FutureCancelledError) and getattr(exc, "reason", None) == "scheduler-connection-lost":
        return True
    return getattr(client, "status", "running") not in ("running", "newly-created")
