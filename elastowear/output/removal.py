"""Whether an existing output directory can be replaced, known before any work.

Replacing ``--out DIR`` renames it aside, moves the finished run into place and deletes the old tree, so
each step must be possible before the run starts, or the old directory could be left half deleted
(or as a hidden ``.DIR.old-*`` sibling):

* renaming ``DIR`` needs write and search permission on its parent (checked by the caller) and ``DIR``
  itself not immutable;
* deleting an entry needs write and search permission on the directory holding it, and the entry not
  immutable or append-only (Linux inode flags, read with the ``FS_IOC_GETFLAGS`` ioctl where the file
  system supports it; root ignores permission bits but not these flags).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

#: ``FS_IOC_GETFLAGS`` and the inode flags that forbid deletion (linux/fs.h).
_FS_IOC_GETFLAGS = 0x80086601
_FS_IMMUTABLE_FL = 0x00000010
_FS_APPEND_FL = 0x00000020


def _pinned(path: Path) -> bool:
    """``path`` carries the immutable or append-only inode flag (False where flags cannot be read)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no such flags
        return False
    try:
        st = os.lstat(path)
    except OSError:
        return False
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        return False  # never open a FIFO or a device to ask
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        return False
    try:
        buf = bytearray(8)
        fcntl.ioctl(fd, _FS_IOC_GETFLAGS, buf)
        value = int.from_bytes(buf[:4], "little")
    except OSError:
        return False
    finally:
        os.close(fd)
    return bool(value & (_FS_IMMUTABLE_FL | _FS_APPEND_FL))


def removal_problem(directory: str | os.PathLike[str]) -> str | None:
    """Why ``directory`` (an existing directory) cannot be renamed aside and deleted with everything in
    it, naming the first path in the way, or ``None`` when it can."""
    root = Path(directory)
    if _pinned(root):
        return f"{str(root)!r} is immutable or append-only (chattr)"
    for here, dirs, files in os.walk(root):
        d = Path(here)
        if (dirs or files) and not os.access(d, os.W_OK | os.X_OK):
            return f"{str(d)!r} is not writable (its entries cannot be deleted)"
        for name in [*dirs, *files]:
            if _pinned(d / name):
                return f"{str(d / name)!r} is immutable or append-only (chattr)"
    return None
