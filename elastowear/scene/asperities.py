"""``[asperities]``: explicit rows, positions, radii and heights, and generated random fields."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import (
    Field,
    PrivateAttr,
    model_validator,
)

from elastowear.scene.base import SceneSection, scene_error
from elastowear.scene.disk_sampling import place_disks


class RandomFieldSpec(SceneSection):
    """``[asperities.random]``: a generated field (centres uniform in a square, no two closer than
    ``min_distance``; normal apex heights and radii)."""

    count: int = Field(ge=1, le=100_000, description="an integer in [1, 100000]")
    side: float = Field(gt=0.0, description="side > 0 (length; centres in [-side/2, side/2]^2)")
    min_distance: float = Field(0.0, ge=0.0, description="min_distance >= 0 (length)")
    height_std: float = Field(0.0, ge=0.0, description="height_std >= 0 (length)")
    radius_std: float = Field(0.0, ge=0.0, description="radius_std >= 0 (length)")
    seed: int = Field(0, ge=0, description="an integer >= 0")


def random_field(spec: RandomFieldSpec, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (n, 2), radii (n,) and apex heights (n,) (length) of a random field, deterministic in
    ``spec.seed``: centres uniform in the square, no two closer than ``min_distance``
    (:func:`elastowear.scene.disk_sampling.place_disks`, O(n log n)), then heights ``N(0, height_std)``,
    then radii ``N(radius, radius_std)`` redrawn where <= 0.

    Raises ``ValueError`` (with the largest count allowed) when the field cannot be placed.
    """
    n, side, d = spec.count, spec.side, spec.min_distance
    rng = np.random.default_rng(spec.seed)
    pts = place_disks(n, side, d, rng)
    heights = rng.normal(0.0, spec.height_std, size=n) if spec.height_std > 0 else np.zeros(n)
    radii = np.full(n, float(radius))
    if spec.radius_std > 0:
        radii = rng.normal(radius, spec.radius_std, size=n)
        bad = radii <= 0
        while bad.any():
            radii[bad] = rng.normal(radius, spec.radius_std, size=int(bad.sum()))
            bad = radii <= 0
    return pts, radii, heights


class AsperitiesSpec(SceneSection):
    """``[asperities]``: spheres of one radius or one radius each, apex heights; a centred row on the x
    axis, explicit centres, or a generated random field."""

    radius: float = Field(1.0, gt=0.0, description="radius > 0 (length)")
    radii: list[Annotated[float, Field(gt=0.0)]] | None = Field(
        None, min_length=1, description="a non-empty list of radii, each > 0 (length), one per asperity")
    count: int | None = Field(None, ge=1, description="an integer >= 1")
    spacing: float | None = Field(None, gt=0.0, description="spacing > 0 (length)")
    positions: list[Annotated[list[float], Field(min_length=2, max_length=2)]] | None = Field(
        None, min_length=1, description="a non-empty list of [x, y] centres (length)")
    heights: list[float] | None = Field(
        None, min_length=1, description="a list of apex heights (length), one per asperity")
    random: RandomFieldSpec | None = Field(None, description="a table (count, side, min_distance, ...)")
    #: the drawn field (centres, radii, heights) as plain tuples, so that scenes compare with ==
    _field: tuple[tuple, tuple, tuple] | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _exclusive_and_defaults(self) -> AsperitiesSpec:
        if self.random is not None:
            given = [k for k in ("count", "spacing", "positions", "heights", "radii")
                     if getattr(self, k) is not None]
            if given:
                raise scene_error("random", "given together with " + ", ".join(
                    f"asperities.{k}" for k in given),
                    "a generated field [asperities.random] excludes count, spacing, positions, heights "
                    "and radii (it draws them)")
            try:
                c, r, z = random_field(self.random, self.radius)
                self._field = (tuple(map(tuple, c.tolist())), tuple(r.tolist()), tuple(z.tolist()))
            except ValueError as exc:
                raise scene_error("asperities.random.count", self.random.count, str(exc)) from None
            return self
        if self.radii is not None and "radius" in self.model_fields_set:
            raise scene_error("radii", "given together with asperities.radius",
                               "give either asperities.radius (all) or asperities.radii (one each)")
        if self.positions is not None:
            given = [k for k in ("count", "spacing") if getattr(self, k) is not None]
            if given:
                raise scene_error("positions", "given together with " + ", ".join(
                    f"asperities.{k}" for k in given),
                    "give either asperities.positions or asperities.count/spacing")
            n = len(self.positions)
        else:
            if self.count is None:
                self.count = 3
            if self.spacing is None:
                self.spacing = 1.0
        n = len(self.positions) if self.positions is not None else int(self.count or 0)
        if self.positions is not None and n > 1:
            c = np.asarray(self.positions, dtype=float)
            order = np.lexsort((c[:, 1], c[:, 0]))
            same = np.flatnonzero(np.all(c[order[1:]] == c[order[:-1]], axis=1))
            if same.size:
                i, j = sorted((int(order[same[0]]), int(order[same[0] + 1])))
                raise scene_error("positions", f"[{i}] and [{j}] both {c[i].tolist()}",
                                  "coincident centres: one sphere each, at distinct centres (merge "
                                  "coincident asperities into one, e.g. with the larger radius)")
        source = "len(asperities.positions)" if self.positions is not None else "asperities.count"
        for key in ("radii", "heights"):
            v = getattr(self, key)
            if v is not None and len(v) != n:
                raise scene_error(key, v, f"one value per asperity: {n} ({source}), {len(v)} given")
        return self

    @property
    def n(self) -> int:
        """Number of asperities."""
        if self._field is not None:
            return len(self._field[0])
        if self.positions is not None:
            return len(self.positions)
        assert self.count is not None  # the validator fills count in when positions are not given
        return int(self.count)

    def centres(self) -> np.ndarray:
        """Asperity centres, shape (n, 2) (length); a row is centred on x = 0."""
        if self._field is not None:
            return np.array(self._field[0], dtype=float).reshape(-1, 2)
        if self.positions is not None:
            return np.array(self.positions, dtype=float).reshape(-1, 2)
        # the validator fills count and spacing in when positions are not given
        assert self.count is not None and self.spacing is not None
        n = int(self.count)
        x = (np.arange(n) - 0.5 * (n - 1)) * float(self.spacing)
        return np.column_stack([x, np.zeros(n)])

    def radii_array(self) -> np.ndarray:
        """Sphere radius of each asperity, shape (n,) (length)."""
        if self._field is not None:
            return np.array(self._field[1], dtype=float)
        if self.radii is not None:
            return np.array(self.radii, dtype=float)
        return np.full(self.n, float(self.radius))

    def heights_array(self) -> np.ndarray:
        """Apex height of each asperity above the common datum, shape (n,) (length)."""
        if self._field is not None:
            return np.array(self._field[2], dtype=float)
        if self.heights is not None:
            return np.array(self.heights, dtype=float)
        return np.zeros(self.n)

    @property
    def uniform(self) -> bool:
        """Equal radii and heights (the paper's idealised systems)."""
        return bool(np.all(self.radii_array() == self.radii_array()[0])
                    and np.all(self.heights_array() == self.heights_array()[0]))

    def mean_radius(self) -> float:
        return float(self.radii_array().mean())

    def resolved(self) -> dict[str, Any]:
        """The explicit ``positions``, ``radii`` and ``heights`` of the system (for summary.json: a generated
        field is repeated exactly from them)."""
        return {"positions": self.centres().tolist(), "radii": self.radii_array().tolist(),
                "heights": self.heights_array().tolist()}

    def spacing_ratio(self) -> float:
        """L' = L/r for the wear path S' = g N dt L'.

        Row: spacing/radius. Explicit positions or a field: mean x distance between neighbours (sorted by
        x) over the mean radius. One asperity: 1 (S' then counts passes of the single asperity, g N dt).
        """
        if self.n == 1:
            return 1.0
        if self.positions is None and self._field is None:
            assert self.spacing is not None  # the validator fills spacing in when positions are not given
            return float(self.spacing) / self.mean_radius()
        x = np.sort(self.centres()[:, 0])
        span = float(x[-1] - x[0])
        return span / ((self.n - 1) * self.mean_radius()) if span > 0.0 else 1.0
