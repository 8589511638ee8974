"""Input files (scenes, DMA master curves, height maps): checked to be regular files of bounded size before
they are opened.

A path that names a FIFO, a socket or a device is never opened (opening a FIFO blocks until a writer
appears; a device such as ``/dev/zero`` never ends), and a file larger than its limit is refused before
any byte is read, so a mistaken path costs neither time nor memory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from elastowear.errors import SceneError

#: Largest scene file (bytes): a scene is a few kB.
MAX_SCENE_BYTES = 16 * 2**20
#: Largest DMA master-curve file (bytes): a master curve is a few hundred rows.
MAX_DMA_BYTES = 16 * 2**20

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"))


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def check_input_file(path: str | os.PathLike[str], key: str, limit: int) -> Path:
    """The path of an input file after checking, without opening it, that it is a regular file of at most
    ``limit`` bytes.

    Parameters
    ----------
    path
        The file (symbolic links are followed).
    key
        What the file is to the user (``scene file``, ``DMA file``, ``surface.file``); every message
        starts with it and the path.
    limit
        Largest size allowed (bytes, >= 0).

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    SceneError
        Missing, not a regular file (directory, FIFO, socket, device), unreadable, or larger than
        ``limit``; the message names ``key``, the path and what is allowed.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise SceneError(f"{key} {str(p)!r}: not found; allowed: an existing file") from None
    except OSError as exc:
        raise SceneError(f"{key} {str(p)!r}: cannot be read ({exc.strerror or exc}); allowed: a readable "
                         "regular file") from None
    if not stat.S_ISREG(st.st_mode):
        raise SceneError(f"{key} {str(p)!r}: is {_kind(st.st_mode)}; allowed: a regular file")
    if st.st_size > limit:
        raise SceneError(f"{key} {str(p)!r}: {st.st_size} bytes, more than {limit} bytes "
                         f"({limit / 2**20:g} MiB, the limit); allowed: a file of at most {limit} bytes")
    return p


def read_input_bytes(path: str | os.PathLike[str], key: str, limit: int) -> bytes:
    """The content of an input file checked by :func:`check_input_file`; at most ``limit`` bytes are read
    even when the file grows between the check and the read (refused then, naming ``key``)."""
    p = check_input_file(path, key, limit)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise SceneError(f"{key} {str(p)!r}: cannot be read ({exc.strerror or exc})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # replaced between the check and the open
            raise SceneError(f"{key} {str(p)!r}: not a regular file; allowed: a regular file")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise SceneError(f"{key} {str(p)!r}: cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise SceneError(f"{key} {str(p)!r}: more than {limit} bytes (the limit); allowed: a file of at "
                         f"most {limit} bytes")
    return data
