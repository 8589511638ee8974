"""Length units of height maps and their conversion factors."""

from __future__ import annotations

from elastowear.topography.errors import SurfaceError

#: Metres per unit, for the units instruments write (both micro signs, U+00B5 and U+03BC, and ``um``).
METRES_PER_UNIT: dict[str, float] = {
    "km": 1e3,
    "m": 1.0,
    "mm": 1e-3,
    "um": 1e-6,
    "\u00b5m": 1e-6,
    "\u03bcm": 1e-6,
    "nm": 1e-9,
    "\u00c5": 1e-10,
    "A": 1e-10,
    "pm": 1e-12,
}
#: Units allowed for the scene's ``surface.length_unit``.
SCENE_UNITS = ("m", "mm", "um", "\u00b5m", "nm")


def canonical_unit(unit: str, key: str) -> str:
    """The unit's canonical spelling (``µm`` for every micrometre spelling).

    Parameters
    ----------
    unit
        A unit as written in a file or a scene (``"m"``, ``"mm"``, ``"um"``, ``"µm"``, ``"nm"``, ...).
    key
        The scene key or file the unit came from, for the error message.
    """
    u = unit.strip()
    if u not in METRES_PER_UNIT:
        raise SurfaceError(f"{key} = {unit!r}: unknown length unit; allowed: {', '.join(METRES_PER_UNIT)}")
    return "\u00b5m" if METRES_PER_UNIT[u] == 1e-6 else ("\u00c5" if u == "A" else u)


def unit_factor(from_unit: str, to_unit: str) -> float:
    """Multiply a length in ``from_unit`` by this to express it in ``to_unit`` (both known units)."""
    return METRES_PER_UNIT[from_unit] / METRES_PER_UNIT[to_unit]
