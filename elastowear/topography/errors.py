"""The error every topography check raises."""

from __future__ import annotations


class SurfaceError(ValueError):
    """A ``[surface]`` input that cannot be used. The message is one line naming the scene key (such as
    ``surface.file``), the offending value and what is allowed."""
