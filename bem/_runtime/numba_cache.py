"""Where numba caches the compiled kernels of ``bem`` and ``wear`` (every kernel is ``cache=True``; ``wear``
imports ``bem`` first, and both are installed together).

:func:`configure` runs once, from ``bem/__init__.py``, before any kernel is decorated (numba picks a
function's cache directory when it is decorated). The rule:

1. ``NUMBA_CACHE_DIR`` set in the environment: numba's own setting, left alone;
2. else, if the ``__pycache__`` of the package and of its subpackages are writable: numba's default
   (the cache next to the sources; an editable or a user-owned install);
3. else (a read-only install: system site-packages, a container image, a shared environment): the user
   cache directory ``$XDG_CACHE_HOME/elastowear/numba`` (``~/.cache/elastowear/numba`` without
   ``XDG_CACHE_HOME``), or, if that cannot be created either, ``<tempdir>/elastowear-numba-<user id>``.
   Without this, numba would try its own user-wide directory and, failing that, refuse to import the
   package ("no locator available").

The directory chosen in case 3 is exported as ``NUMBA_CACHE_DIR``, so that processes started from this one
(Dask workers) use the same cache.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

#: Sub-directory of the user cache directory (case 3).
APP_SUBDIR = ("elastowear", "numba")


def _writable(directory: Path) -> bool:
    """``directory`` exists or can be created, and a file can be created in it (what numba checks)."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


def user_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/elastowear/numba``, or ``~/.cache/elastowear/numba`` (XDG base directories)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).joinpath(*APP_SUBDIR)


def choose_cache_dir(package_dir: Path) -> Path | None:
    """The cache directory to impose (case 3 above), or ``None`` to leave numba's choice (cases 1, 2)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    packages = [package_dir, *(p.parent for p in sorted(package_dir.glob("*/__init__.py")))]
    if all(_writable(p / "__pycache__") for p in packages):
        return None
    user = os.getuid() if hasattr(os, "getuid") else os.getlogin()
    for candidate in (user_cache_dir(), Path(tempfile.gettempdir()) / f"elastowear-numba-{user}"):
        if _writable(candidate):
            return candidate
    return None


def configure(package_dir: Path | None = None) -> Path | None:
    """Apply the rule above for the package in ``package_dir`` (default: ``bem``'s directory); returns the
    directory imposed, if any. Must run before the first ``@numba.njit(cache=True)`` of the package."""
    chosen = choose_cache_dir(package_dir or Path(__file__).resolve().parent)
    if chosen is not None:
        os.environ["NUMBA_CACHE_DIR"] = str(chosen)
        import numba.core.config

        # numba declares its config names inside a reload function, so its inline types lack CACHE_DIR.
        numba.core.config.CACHE_DIR = str(chosen)  # type: ignore[attr-defined]
    return chosen
