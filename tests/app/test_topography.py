"""Height maps for ``[surface]``: readers against the instrument files and SurfaceTopography, preparation
(units, detrending, missing data, sliding frame, grid) against exact results, and the refusals."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from elastowear import topography as topo
from elastowear.topography import SurfaceError
from elastowear.topography import read as topo_read


def _shared_topography() -> Path:
    """The measured files: ``$ELASTOWEAR_SHARED/data/topography``, else ``shared/data/topography`` beside the
    checkout or one of its parent directories."""
    env = os.environ.get("ELASTOWEAR_SHARED")
    roots = ([Path(env)] if env else []) + [p / "shared" for p in Path(__file__).resolve().parents]
    for root in roots:
        if (root / "data" / "topography").is_dir():
            return root / "data" / "topography"
    return Path("shared/data/topography")


DATA = _shared_topography()
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="shared/data/topography not found")


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def _write_matrix(path: Path, heights: np.ndarray, header: list[str] | None = None,
                  fmt: str = "%.17g") -> Path:
    """A text matrix: one row per y (rows in increasing y), values along x."""
    with open(path, "w", encoding="utf-8") as f:
        for line in header or []:
            f.write(line + "\n")
        np.savetxt(f, heights.T, fmt=fmt)
    return path


# ---------------------------------------------------------------------------------------------- reading
README_TABLE = [
    # file, pixels, size in the README's unit, README unit, factor from the file's unit, rms slope, digits
    ("sur-2.sur", (563, 484), (1.961, 1.686), "mm", 1.0, 0.008, 3),
    ("mi-1.mi", (256, 256), (20.0, 20.0), "\u00b5m", 1.0, 0.023, 3),
    ("matrix-3.txt", (256, 256), (10.0, 10.0), "m", 1e6, 0.19, 2),
]


@needs_data
@pytest.mark.parametrize(("name", "pixels", "size", "unit", "to_readme", "slope", "digits"), README_TABLE)
def test_shared_files_match_the_readme(name, pixels, size, unit, to_readme, slope, digits):
    if not name.endswith(".txt"):
        pytest.importorskip("SurfaceTopography")
    hm = topo.read_height_map(DATA / name)
    assert hm.pixels == pixels
    assert hm.unit == unit
    assert hm.physical_size is not None and hm.pixel_size is not None
    # the README gives sizes in mm / µm to its printed digits
    assert np.allclose(np.array(hm.physical_size) * to_readme, size, rtol=0, atol=0.0005 * max(size))
    assert hm.missing_count == 0
    assert round(topo.rms_slope(hm.heights, hm.pixel_size), digits) == slope


@needs_data
def test_own_text_reader_agrees_with_surface_topography():
    st = pytest.importorskip("SurfaceTopography")
    ours = topo.read_height_map(DATA / "matrix-3.txt")
    theirs = st.read_topography(str(DATA / "matrix-3.txt"))
    assert theirs.unit == ours.unit == "m"
    assert ours.heights.shape == tuple(theirs.nb_grid_pts)
    np.testing.assert_array_equal(ours.heights, theirs.heights())  # the same decimal strings parsed
    assert ours.physical_size is not None
    np.testing.assert_allclose(ours.physical_size, theirs.physical_sizes, rtol=1e-14)
    # SurfaceTopography averages both difference components over the (nx-1)(ny-1) pixels where both exist,
    # this reader each over its own differences: the same statistic up to one edge row, O(1/n)
    n = min(ours.pixels)
    # 2/n is that estimate, not a measurement: measured 2.1e-4 at n = 256
    assert topo.rms_slope(ours.heights, ours.pixel_size) == pytest.approx(theirs.rms_gradient(), rel=2 / n)


@needs_data
def test_instrument_reading_agrees_with_surface_topography():
    st = pytest.importorskip("SurfaceTopography")
    for name in ("sur-2.sur", "mi-1.mi"):
        ours = topo.read_height_map(DATA / name)
        theirs = st.read_topography(str(DATA / name))
        np.testing.assert_array_equal(ours.heights, theirs.heights())
        assert ours.provenance["format"] == name.rsplit(".", 1)[1]
        assert ours.provenance["pixels"] == list(theirs.nb_grid_pts)


def test_npy_npz_text_and_xyz_read_the_same_map(tmp_path):
    h = _rng().normal(size=(9, 6))
    np.save(tmp_path / "a.npy", h)
    np.save(tmp_path / "f.npy", np.asfortranarray(h))
    np.savez(tmp_path / "one.npz", whatever=h)
    np.savez(tmp_path / "named.npz", heights=h, other=np.zeros(3))
    _write_matrix(tmp_path / "m.txt", h)
    np.savetxt(tmp_path / "c.csv", h.T, delimiter=",", fmt="%.17g")
    dx, dy = 0.25, 0.25
    x, y = np.meshgrid((np.arange(9) + 3) * dx, (np.arange(6) - 2) * dy, indexing="ij")
    cols = np.column_stack([x.ravel(), y.ravel(), h.ravel()])[_rng(1).permutation(h.size)]
    np.savetxt(tmp_path / "s.xyz", cols, fmt="%.17g", header="x y z")
    for name in ("a.npy", "f.npy", "one.npz", "named.npz", "m.txt", "c.csv", "s.xyz"):
        hm = topo.read_height_map(tmp_path / name)
        np.testing.assert_array_equal(hm.heights, h, err_msg=name)
        assert hm.unit is None
    xyz = topo.read_height_map(tmp_path / "s.xyz")
    assert xyz.pixel_size == pytest.approx((dx, dy), rel=1e-12)
    assert topo.read_height_map(tmp_path / "m.txt").pixel_size is None


def test_xyz_absent_points_are_missing_pixels(tmp_path):
    x, y = np.meshgrid(np.arange(5.0), np.arange(4.0), indexing="ij")
    keep = np.ones(20, dtype=bool)
    keep[[3, 11]] = False
    cols = np.column_stack([x.ravel(), y.ravel(), (x + y).ravel()])[keep]
    np.savetxt(tmp_path / "g.xyz", cols)
    hm = topo.read_height_map(tmp_path / "g.xyz")
    assert hm.missing_count == 2 and hm.mask.ravel()[[3, 11]].all()


def test_gwyddion_header_gives_size_and_units(tmp_path):
    h = _rng().normal(size=(8, 5)) * 1e-8
    p = _write_matrix(tmp_path / "g.txt", h, ["# Channel: Z", "# Width: 4.0 µm", "# Height: 2.5 µm",
                                             "# Value units: m"])
    hm = topo.read_height_map(p)
    assert hm.unit == "m"
    assert hm.physical_size == pytest.approx((4e-6, 2.5e-6), rel=1e-14)
    assert hm.pixel_size == pytest.approx((0.5e-6, 0.5e-6), rel=1e-14)


def test_the_same_map_in_m_and_in_um_reads_the_same(tmp_path):
    h_um = _rng().normal(size=(12, 10)) * 0.05  # micrometres
    in_m = _write_matrix(tmp_path / "m.txt", h_um * 1e-6, ["# Width: 0.0012 mm",
                                                          "# Height: 1.0 µm", "# Value units: m"])
    in_um = _write_matrix(tmp_path / "um.txt", h_um, ["# Width: 1.2 µm", "# Height: 1000 nm",
                                                     "# Value units: um"])
    a = topo.load_surface({"file": in_m.name, "length_unit": "um", "detrend": "none"}, tmp_path)
    b = topo.load_surface({"file": in_um.name, "length_unit": "µm", "detrend": "none"}, tmp_path)
    np.testing.assert_allclose(a.heights, b.heights, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(a.heights, h_um, rtol=1e-13)
    assert a.pixel_size == pytest.approx(b.pixel_size, rel=1e-13) == pytest.approx(0.1, rel=1e-13)
    c = topo.load_surface({"file": in_m.name, "length_unit": "nm", "detrend": "none"}, tmp_path)
    np.testing.assert_allclose(c.heights, h_um * 1e3, rtol=1e-13)
    assert c.report["rms_slope"] == pytest.approx(a.report["rms_slope"], rel=1e-12)  # slope: no unit


# ---------------------------------------------------------------------------------------------- detrend
def _grid(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    return np.meshgrid(np.linspace(-1, 1, nx), np.linspace(-1, 1, ny), indexing="ij")


@pytest.mark.parametrize(("mode", "form"), [
    ("mean", lambda x, y: 3.5 + 0 * x),
    ("plane", lambda x, y: 2.0 - 0.7 * x + 0.3 * y),
    ("curvature", lambda x, y: 1.0 + 0.2 * x - 0.4 * y + 0.9 * x * x - 0.5 * x * y + 0.3 * y * y),
])
def test_detrend_removes_its_form_exactly_and_is_invariant_to_adding_it(mode, form):
    x, y = _grid(37, 23)
    mask = _rng(2).random(x.shape) < 0.2
    exact, _ = topo.detrend(form(x, y) * 1e3, mask, mode)
    assert np.nanmax(np.abs(exact)) < 1e-12 * 1e3
    rough = _rng(3).normal(size=x.shape)
    base, _ = topo.detrend(rough, mask, mode)
    shifted, _ = topo.detrend(rough + form(x, y), mask, mode)
    np.testing.assert_allclose(shifted[~mask], base[~mask], rtol=0, atol=1e-13)
    assert np.isnan(base[mask]).all()


def test_detrend_is_the_least_squares_fit_over_valid_pixels():
    x, y = _grid(15, 11)
    mask = _rng(4).random(x.shape) < 0.3
    h = _rng(5).normal(size=x.shape) + 2 * x
    res, _ = topo.detrend(h, mask, "curvature")
    v = ~mask
    design = np.column_stack([np.ones(v.sum()), x[v], y[v], x[v] ** 2, x[v] * y[v], y[v] ** 2])
    coef = np.linalg.lstsq(design, h[v], rcond=None)[0]
    np.testing.assert_allclose(res[v], h[v] - design @ coef, atol=1e-12, rtol=0)


# ---------------------------------------------------------------------------------------------- missing
def test_harmonic_fill_is_exact_for_a_harmonic_quadratic():
    x, y = np.meshgrid(np.arange(40.0), np.arange(30.0), indexing="ij")
    h = x * x - y * y + 3 * x * y - 2 * x + 5  # the 5-point stencil is exact for quadratics
    mask = np.zeros(h.shape, dtype=bool)
    mask[10:20, 5:25] = True
    mask[30:33, 2:4] = True
    filled = topo.harmonic_fill(np.where(mask, np.nan, h), mask)
    np.testing.assert_allclose(filled, h, rtol=0, atol=1e-12 * np.abs(h).max())


def test_harmonic_fill_converges_at_second_order():
    errors = []
    for n in (16, 32, 64):
        x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1), indexing="ij")
        u = np.exp(x) * np.sin(y)  # harmonic, not a polynomial: the stencil error is O(h^2)
        hole = (np.abs(x - 0.5) < 0.25) & (np.abs(y - 0.5) < 0.3)
        errors.append(np.abs(topo.harmonic_fill(np.where(hole, np.nan, u), hole) - u).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.1), orders


def test_harmonic_fill_at_an_edge_has_zero_normal_derivative():
    x, y = np.meshgrid(np.arange(20.0), np.arange(12.0), indexing="ij")
    h = 0.5 * y - 1.0  # depends on y only: zero x derivative at the x edges
    mask = np.zeros(h.shape, dtype=bool)
    mask[:4, 3:8] = True  # touches the edge x = 0
    np.testing.assert_allclose(topo.harmonic_fill(np.where(mask, np.nan, h), mask), h, atol=1e-13, rtol=0)


def test_periodic_fill_wraps_round():
    x = np.arange(16) * 2 * np.pi / 16
    h = np.cos(x)[:, None] * np.ones(8)[None, :]
    mask = np.zeros(h.shape, dtype=bool)
    mask[0, :] = True  # the whole column at the wrap: fill from both neighbours across the edge
    filled = topo.harmonic_fill(np.where(mask, np.nan, h), mask, periodic=True)
    assert filled[0, 0] == pytest.approx(0.5 * (h[1, 0] + h[-1, 0]), abs=1e-14)


def _brute_largest(mask: np.ndarray) -> int:
    nx, ny = mask.shape
    best = 0
    for i0 in range(nx):
        for i1 in range(i0 + 1, nx + 1):
            for j0 in range(ny):
                for j1 in range(j0 + 1, ny + 1):
                    if not mask[i0:i1, j0:j1].any():
                        best = max(best, (i1 - i0) * (j1 - j0))
    return best


def test_crop_rectangle_is_maximal():
    rng = _rng(6)
    for _ in range(150):
        mask = rng.random((int(rng.integers(1, 8)), int(rng.integers(1, 8)))) < rng.uniform(0.1, 0.6)
        sx, sy = topo.largest_valid_rectangle(mask)
        area = (sx.stop - sx.start) * (sy.stop - sy.start)
        assert not mask[sx, sy].any()
        assert area == _brute_largest(mask), mask


def test_missing_rules_through_load_surface(tmp_path):
    h = _rng(7).normal(size=(30, 20))
    h[4:7, 3:5] = np.nan
    h[25, 18] = np.nan
    np.save(tmp_path / "holes.npy", h)
    with pytest.raises(SurfaceError, match=r"surface.missing = 'refuse'.* 7 of 600 pixels"):
        topo.load_surface({"file": "holes.npy", "pixel_size": 1.0}, tmp_path)
    filled = topo.load_surface({"file": "holes.npy", "pixel_size": 1.0, "missing": "fill",
                                "detrend": "none"}, tmp_path)
    assert filled.report["missing_count"] == 7 and np.isfinite(filled.heights).all()
    valid = np.isfinite(h)
    np.testing.assert_array_equal(filled.heights[valid], h[valid])
    cropped = topo.load_surface({"file": "holes.npy", "pixel_size": 1.0, "missing": "crop",
                                 "detrend": "none"}, tmp_path)
    assert cropped.report["missing"] == "crop" and cropped.report["missing_count"] == 7
    (i0, i1), (j0, j1) = cropped.report["crop"]
    np.testing.assert_array_equal(cropped.heights, h[i0:i1, j0:j1])
    assert cropped.heights.size == _brute_largest(~valid)


# ---------------------------------------------------------------------------------------------- resample
def test_rotation_by_0_is_the_identity_and_by_90_is_rot90():
    h = _rng(8).normal(size=(11, 7))
    r0, p0 = topo.rotate(h, (0.5, 0.5), 0.0)
    np.testing.assert_allclose(r0, h, rtol=0, atol=1e-13)
    assert p0 == 0.5
    for angle, k in ((90.0, -1), (-90.0, 1), (180.0, 2), (270.0, 1)):
        r, _ = topo.rotate(h, (0.5, 0.5), angle)
        np.testing.assert_allclose(r, np.rot90(h, k), rtol=0, atol=1e-13, err_msg=str(angle))


def test_rotation_through_load_surface_turns_the_sliding_direction_to_x(tmp_path):
    x, y = np.meshgrid(np.arange(16.0), np.arange(10.0), indexing="ij")
    np.save(tmp_path / "ramp.npy", 0.01 * y)  # rises along the file's y
    s = topo.load_surface({"file": "ramp.npy", "pixel_size": 1.0, "detrend": "none", "sliding_angle": 90.0},
                          tmp_path)
    assert s.pixels == (10, 16)
    np.testing.assert_allclose(np.diff(s.heights, axis=0), 0.01, atol=1e-13, rtol=0)  # y is the sliding x
    np.testing.assert_allclose(np.diff(s.heights, axis=1), 0.0, atol=1e-13)


def test_rectangular_pixels_are_resampled_to_square_ones(tmp_path):
    x, y = np.meshgrid(np.arange(12) * 0.5, np.arange(20) * 0.25, indexing="ij")  # dx = 0.5, dy = 0.25
    _write_matrix(tmp_path / "r.txt", 0.02 * x - 0.01 * y, ["# Width: 6 mm", "# Height: 5 mm",
                                                           "# Value units: mm"])
    s = topo.load_surface({"file": "r.txt", "length_unit": "mm", "detrend": "none"}, tmp_path)
    assert s.pixel_size == pytest.approx(0.25, rel=1e-14) and s.pixels == (24, 20)
    np.testing.assert_allclose(np.diff(s.heights, axis=0), 0.02 * 0.25, atol=1e-13, rtol=0)
    np.testing.assert_allclose(np.diff(s.heights, axis=1), -0.01 * 0.25, atol=1e-13, rtol=0)
    _refused(r"surface.periodic = true: the map's pixels are 0.5 x 0.25",
             {"file": "r.txt", "length_unit": "mm", "periodic": True}, tmp_path)


@pytest.mark.parametrize("w, h", [(3.0, 2.0), (2.0, 3.0), (10.0, 1.0), (1.0, 10.0)])
def test_inscribed_rectangle_is_inside_and_maximal(w, h):
    # wide and tall maps, and thin ones (short side <= 2 sin cos x long side: the corners touch the long
    # sides only)
    for deg in (10.0, 30.0, 45.0, 60.0, 80.0):
        a = math.radians(deg)
        wr, hr = topo.inscribed_rectangle(w, h, a)
        # corners of the inscribed rectangle, turned back into the original frame, lie inside it
        corners = np.array([[sx * wr / 2, sy * hr / 2] for sx in (-1, 1) for sy in (-1, 1)])
        c, s = math.cos(a), math.sin(a)
        back = corners @ np.array([[c, s], [-s, c]])
        assert np.all(np.abs(back[:, 0]) <= w / 2 + 1e-12) and np.all(np.abs(back[:, 1]) <= h / 2 + 1e-12)
        # brute force over aspect ratios: no larger centred rectangle fits
        best = 0.0
        for t in np.linspace(0.01, np.pi / 2 - 0.01, 2000):
            # a centred rectangle of aspect angle t touching the rotated boundary
            u, v = math.cos(t), math.sin(t)
            scale = min(w / 2 / (abs(u * c) + abs(v * s)), h / 2 / (abs(u * s) + abs(v * c)))
            best = max(best, 4 * scale * scale * u * v)
        assert wr * hr >= best * (1 - 1e-4)


def test_rotation_is_fourth_order_accurate_in_the_interior():
    def f(x, y):
        return np.sin(2 * np.pi * x / 0.5 + 0.3) * np.cos(2 * np.pi * y / 0.7)

    errors = []
    a = math.radians(30.0)
    for n in (64, 128, 256):
        d = 1.0 / n
        c = (np.arange(n) + 0.5) * d
        r, p = topo.rotate(f(c[:, None], c[None, :]), (d, d), 30.0)
        xs = (np.arange(r.shape[0]) - 0.5 * (r.shape[0] - 1)) * p
        ys = (np.arange(r.shape[1]) - 0.5 * (r.shape[1] - 1)) * p
        x = xs[:, None] * math.cos(a) - ys[None, :] * math.sin(a) + 0.5
        y = xs[:, None] * math.sin(a) + ys[None, :] * math.cos(a) + 0.5
        m = r.shape[0] // 10  # the interior: a fixed fraction away from the edges
        errors.append(np.abs(r - f(x, y))[m:-m, m:-m].max())
    order = math.log2(errors[1] / errors[2])
    assert 3.7 < order < 4.5, errors


def test_coarsen_keeps_the_mean_and_refine_reproduces_a_plane():
    h = _rng(9).normal(size=(24, 18))
    coarse, dropped = topo.coarsen(h, 3)
    assert coarse.shape == (8, 6) and dropped == (0, 0)
    assert coarse.mean() == pytest.approx(h.mean(), abs=1e-15)
    np.testing.assert_allclose(coarse[1, 2], h[3:6, 6:9].mean(), rtol=1e-14)
    x, y = np.meshgrid(np.arange(10.0), np.arange(8.0), indexing="ij")
    fine = topo.refine(1.0 + 0.3 * x - 0.2 * y, 4)
    xf, yf = np.meshgrid((np.arange(40) + 0.5) / 4 - 0.5, (np.arange(32) + 0.5) / 4 - 0.5, indexing="ij")
    np.testing.assert_allclose(fine, 1.0 + 0.3 * xf - 0.2 * yf, atol=1e-13, rtol=0)
    periodic = topo.refine(h, 2, periodic=True)
    assert periodic.mean() == pytest.approx(h.mean(), abs=1e-14)
    np.testing.assert_allclose(topo.coarsen(topo.refine(h, 2, periodic=True), 2, periodic=True)[0].mean(),
                               h.mean(), atol=1e-14, rtol=0)


def test_mesh_refine_and_coarsen_through_load_surface(tmp_path):
    np.save(tmp_path / "h.npy", _rng(10).normal(size=(20, 12)))
    fine = topo.load_surface({"file": "h.npy", "pixel_size": 0.5}, tmp_path, refine=2)
    assert fine.pixels == (40, 24) and fine.pixel_size == 0.25 and fine.size == (10.0, 6.0)
    coarse = topo.load_surface({"file": "h.npy", "pixel_size": 0.5}, tmp_path, coarsen=4)
    assert coarse.pixels == (5, 3) and coarse.pixel_size == 2.0


# ---------------------------------------------------------------------------------------------- statistics
def test_rms_slope_of_a_plane_and_of_a_sine():
    x, y = np.meshgrid(np.arange(50.0) * 0.1, np.arange(40.0) * 0.1, indexing="ij")
    plane = 0.03 * x - 0.04 * y
    assert topo.rms_slope(plane, (0.1, 0.1)) == pytest.approx(0.05, rel=1e-12)
    assert topo.rms_slope_central(plane, (0.1, 0.1)) == pytest.approx(0.05, rel=1e-12)
    n, d = 64, 1.0 / 64
    k = 2 * np.pi * 8  # 8 pixels per wavelength on a periodic grid
    s = np.sin(k * np.arange(n) * d)[:, None] * np.ones(n)[None, :]
    # exact transfer functions of the two differences: 2 sin(k d / 2) / d and sin(k d) / d
    forward = 2 * math.sin(k * d / 2) / d / math.sqrt(2)
    central = math.sin(k * d) / d / math.sqrt(2)
    assert topo.rms_slope(s, (d, d), periodic=True) == pytest.approx(forward, rel=1e-12)
    assert topo.rms_slope_central(s, (d, d), periodic=True) == pytest.approx(central, rel=1e-12)
    assert topo.rms_height(s) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


# ---------------------------------------------------------------------------------------------- refusals
def _refused(match: str, section: dict, base: Path, **kw) -> None:
    with pytest.raises(SurfaceError, match=match) as info:
        topo.load_surface(section, base, **kw)
    assert "\n" not in str(info.value)


def test_not_a_height_map_is_refused(tmp_path):
    np.save(tmp_path / "one.npy", np.zeros(10))
    np.save(tmp_path / "three.npy", np.zeros((3, 3, 3)))
    np.save(tmp_path / "text.npy", np.array([["a", "b"], ["c", "d"]]))
    np.save(tmp_path / "cplx.npy", np.zeros((3, 3), dtype=complex))
    np.save(tmp_path / "obj.npy", np.array([[1, None], [2, 3]], dtype=object), allow_pickle=True)
    (tmp_path / "words.txt").write_text("1 2 3\n4 five 6\n")
    (tmp_path / "line.txt").write_text("1 2 3 4\n")
    np.savez(tmp_path / "two.npz", a=np.zeros((3, 3)), b=np.zeros((3, 3)))
    cases = {"one.npy": "1-D array", "three.npy": "3-D array", "text.npy": "type <U1", "cplx.npy": "complex",
             "obj.npy": "Python objects", "words.txt": "not a number", "line.txt": "at least 2 x 2",
             "two.npz": r"\['a', 'b'\]"}
    for name, why in cases.items():
        _refused(rf"surface.file = .*{name}.*{why}", {"file": name, "pixel_size": 1.0}, tmp_path)


def test_ragged_empty_all_nan_and_truncated_files_are_refused(tmp_path):
    (tmp_path / "ragged.txt").write_text("1 2 3\n4 5 6\n7 8\n")
    (tmp_path / "empty.npy").write_bytes(b"")
    (tmp_path / "header.txt").write_text("# Width: 1 mm\n\n")
    np.save(tmp_path / "nan.npy", np.full((4, 4), np.nan))
    np.save(tmp_path / "full.npy", _rng().normal(size=(64, 64)))
    raw = (tmp_path / "full.npy").read_bytes()
    (tmp_path / "cut.npy").write_bytes(raw[: len(raw) - 100])
    np.savez(tmp_path / "full.npz", heights=_rng().normal(size=(64, 64)))
    raw = (tmp_path / "full.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(raw[: len(raw) // 2])
    cases = {"ragged.txt": "data line 3 has 2 values, expected 3", "empty.npy": "is empty",
             "header.txt": "no data lines", "nan.npy": "no valid pixel: all 16", "cut.npy": "truncated",
             "cut.npz": "not a valid .npz"}
    for name, why in cases.items():
        _refused(rf"surface.file = .*{name}.*{why}", {"file": name, "pixel_size": 1.0}, tmp_path)


@needs_data
def test_truncated_instrument_file_is_refused(tmp_path):
    pytest.importorskip("SurfaceTopography")
    raw = (DATA / "sur-2.sur").read_bytes()
    (tmp_path / "cut.sur").write_bytes(raw[: len(raw) // 2])
    (tmp_path / "stub.sur").write_bytes(raw[:100])
    _refused(r"surface.file = .*cut.sur.*damaged or truncated", {"file": "cut.sur", "length_unit": "mm"},
             tmp_path)
    _refused(r"surface.file = .*stub.sur.*cannot be read by SurfaceTopography",
             {"file": "stub.sur", "length_unit": "mm"}, tmp_path)


def test_non_uniform_or_duplicated_xyz_is_refused(tmp_path):
    x, y = np.meshgrid([0.0, 1.0, 2.1, 3.0], [0.0, 1.0, 2.0], indexing="ij")
    np.savetxt(tmp_path / "skew.xyz", np.column_stack([x.ravel(), y.ravel(), y.ravel()]))
    _refused(r"skew.xyz.*x coordinates are not uniformly spaced", {"file": "skew.xyz"}, tmp_path)
    x, y = np.meshgrid([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel(), y.ravel()])
    np.savetxt(tmp_path / "dup.xyz", np.vstack([pts, pts[:1]]))
    _refused(r"dup.xyz.*same \(x, y\) point more than once", {"file": "dup.xyz"}, tmp_path)


def test_too_large_files_and_maps_are_refused_before_reading(tmp_path, monkeypatch):
    big = tmp_path / "big.npy"
    with open(big, "wb") as f:  # a sparse file larger than the cap: refused from its size alone
        f.truncate(topo_read.MAX_FILE_BYTES + 1)
    _refused(rf"big.npy.*{topo_read.MAX_FILE_BYTES + 1} bytes, more than the limit of "
             rf"{topo_read.MAX_FILE_BYTES}", {"file": "big.npy", "pixel_size": 1.0}, tmp_path)
    # a header announcing 200000 x 200000 pixels, with no data behind it: refused on the header
    header = tmp_path / "huge.npy"
    with open(header, "wb") as f:
        np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False,
                                                 "shape": (200000, 200000)})
    _refused(r"huge.npy.*200000 x 200000 map needs about .* bytes", {"file": "huge.npy", "pixel_size": 1.0},
             tmp_path)
    _refused(r"surface.synthetic.pixels = \[100000, 100000\]: the map needs about .* more than the limit",
             {"synthetic": {**SYNTH, "pixels": [100000, 100000], "size": [100.0, 100.0]}}, tmp_path)
    np.save(tmp_path / "ok.npy", np.zeros((64, 64)))
    _refused(r"mesh.refine = 1000: the refined 64000 x 64000 map needs about",
             {"file": "ok.npy", "pixel_size": 1.0}, tmp_path, refine=1000)
    monkeypatch.setattr(topo_read, "MAX_MAP_BYTES", 1000)
    _write_matrix(tmp_path / "m.txt", np.zeros((30, 30)))
    _refused(r"m.txt.*needs about .* more than the limit of 1000", {"file": "m.txt", "pixel_size": 1.0},
             tmp_path)


def test_special_files_and_unknown_formats_are_refused(tmp_path, monkeypatch):
    fifo = tmp_path / "pipe.npy"
    os.mkfifo(fifo)  # reading it would block: the refusal comes from stat alone
    _refused(r"pipe.npy.*not a regular file", {"file": "pipe.npy", "pixel_size": 1.0}, tmp_path)
    (tmp_path / "dir.npy").mkdir()
    _refused(r"dir.npy.*not a regular file", {"file": "dir.npy", "pixel_size": 1.0}, tmp_path)
    _refused(r"absent.npy.*cannot be opened", {"file": "absent.npy", "pixel_size": 1.0}, tmp_path)
    (tmp_path / "map.png").write_bytes(b"\x89PNG")
    _refused(r"surface.file = .*map.png.*unknown height-map format '.png'; allowed: .*\.npy",
             {"file": "map.png"}, tmp_path)
    monkeypatch.setattr(topo_read, "_surface_topography", lambda: None)
    (tmp_path / "scan.sur").write_bytes(b"DIGITAL SURF")
    _refused(r"surface.file = .*scan.sur.*needs the optional extra 'topography'", {"file": "scan.sur"},
             tmp_path)


@needs_data
def test_units_are_never_guessed(tmp_path):
    shutil.copy(DATA / "matrix-3.txt", tmp_path / "m.txt")
    _refused(r"surface.length_unit is required: .*m.txt.* gives lengths in 'm'", {"file": "m.txt"}, tmp_path)
    _refused(r"surface.pixel_size = 1.0: .*carries its own pixel size", {"file": "m.txt", "length_unit": "m",
                                                                         "pixel_size": 1.0}, tmp_path)
    np.save(tmp_path / "bare.npy", np.zeros((4, 4)))
    _refused(r"surface.pixel_size is required", {"file": "bare.npy"}, tmp_path)
    _refused(r"surface.length_unit = 'inch': allowed", {"file": "m.txt", "length_unit": "inch"}, tmp_path)


def test_scene_keys_are_checked_by_name(tmp_path):
    np.save(tmp_path / "h.npy", np.zeros((4, 4)))
    base = {"file": "h.npy", "pixel_size": 1.0}
    _refused(r"surface.colour: unknown key", {**base, "colour": 1}, tmp_path)
    _refused(r"surface.detrend = 'cubic': allowed", {**base, "detrend": "cubic"}, tmp_path)
    _refused(r"surface.missing = 'ignore': allowed", {**base, "missing": "ignore"}, tmp_path)
    _refused(r"surface.model = 'grid': allowed", {**base, "model": "grid"}, tmp_path)
    _refused(r"surface.height_scale = -1.0: a positive number", {**base, "height_scale": -1.0}, tmp_path)
    _refused(r"surface.sliding_angle = 'x': a finite number", {**base, "sliding_angle": "x"}, tmp_path)
    _refused(r"surface.periodic = 1: true or false", {**base, "periodic": 1}, tmp_path)
    _refused(r"surface.sliding_angle = 10.0: a periodic map cannot be rotated",
             {**base, "periodic": True, "sliding_angle": 10.0}, tmp_path)
    _refused(r"mesh.refine = 0: a whole number", base, tmp_path, refine=0)
    _refused(r"give at most one of them", base, tmp_path, refine=2, coarsen=2)
    _refused(r"exactly one of surface.file and \[surface.synthetic\]", {"pixel_size": 1.0}, tmp_path)


# ---------------------------------------------------------------------------------------------- synthetic
SYNTH = {"size": [1.0, 1.0], "pixels": [256, 256], "hurst": 0.8, "rms_slope": 0.05,
         "short_cutoff": 1 / 32, "long_cutoff": 0.25, "seed": 1}


def _radial_fit(h: np.ndarray, size: float, q_lo: float, q_hi: float) -> tuple[np.ndarray, np.ndarray]:
    n = h.shape[0]
    q1 = 2 * np.pi * np.fft.fftfreq(n, d=size / n)
    q = np.hypot(q1[:, None], q1[None, :])
    power = np.abs(np.fft.fft2(h)) ** 2
    edges = np.geomspace(q_lo, q_hi, 13)
    which = np.digitize(q.ravel(), edges)
    inside = (which >= 1) & (which <= 12)
    sums = np.bincount(which[inside], weights=power.ravel()[inside], minlength=13)[1:13]
    counts = np.bincount(which[inside], minlength=13)[1:13]
    log_q = np.bincount(which[inside], weights=np.log(q.ravel()[inside]), minlength=13)[1:13]
    return np.exp(log_q / counts), sums / counts


def test_synthetic_spectrum_slope_is_minus_two_one_plus_h():
    # 512 x 512, cut-offs at 4 pixels and 64 pixels: a decade and more of self-affine wavenumbers. The
    # radially averaged |H(q)|^2 (12 log-spaced bins strictly between the cut-offs) of one seed scatters
    # by about 0.03 in fitted slope (mostly from the few modes of the lowest bins); four seeds are averaged
    wide = {**SYNTH, "pixels": [512, 512], "short_cutoff": 1 / 128, "long_cutoff": 1 / 8}
    qs, qr = 2 * np.pi * 128, 2 * np.pi * 8
    for hurst in (0.5, 0.8):
        spectra = [_radial_fit(topo.synthesise(topo.synthetic_spec({**wide, "hurst": hurst, "seed": s})),
                               1.0, qr * 1.05, qs * 0.95) for s in range(4)]
        qc = spectra[0][0]
        mean_power = np.mean([p for _, p in spectra], axis=0)
        slope = np.polyfit(np.log(qc), np.log(mean_power), 1)[0]
        assert abs(slope - (-2 * (1 + hurst))) < 0.05, (hurst, slope)
    # above the short cut-off and at q = 0 there is no power at all
    h = topo.synthesise(topo.synthetic_spec(wide))
    q1 = 2 * np.pi * np.fft.fftfreq(512, d=1 / 512)
    q = np.hypot(q1[:, None], q1[None, :])
    power = np.abs(np.fft.fft2(h)) ** 2
    assert power[(q > qs * 1.001) | (q == 0)].sum() < 1e-24 * power.sum()
    # the whole spectrum is C(q) of the spec, roll-off included: |H|^2 / C(q) has the same mean below the
    # roll-off (a flat C) as between the cut-offs (about 200 modes below, each exponentially distributed:
    # 10 % scatter of one seed's mean, 5 % over four seeds; the bound is four of those)
    shape = topo.power_spectrum_shape(q, 0.8, 1 / 128, 1 / 8)
    low, band = (q > 0) & (q < qr), (q >= qr) & (q <= qs)
    ratios = []
    for s in range(4):
        p = np.abs(np.fft.fft2(topo.synthesise(topo.synthetic_spec({**wide, "seed": s})))) ** 2
        ratios.append(np.mean(p[low] / shape[low]) / np.mean(p[band] / shape[band]))
    assert abs(np.mean(ratios) - 1.0) < 0.2, ratios  # statistical: measured 0.021


def test_synthetic_rms_is_the_spec():
    by_height = {k: v for k, v in SYNTH.items() if k != "rms_slope"} | {"rms_height": 0.01}
    h = topo.synthesise(topo.synthetic_spec(by_height))
    # the realised field is normalised: its rms height, here from its Fourier coefficients (Parseval), is
    # the spec to rounding
    assert float(np.sqrt(np.sum(np.abs(np.fft.fft2(h)) ** 2)) / h.size) == pytest.approx(0.01, rel=1e-12)
    assert abs(h.mean()) < 1e-15
    assert h.dtype == np.float64 and np.isrealobj(h)
    # rms slope: the exact gradient of the trigonometric polynomial; check it independently by
    # neighbour differences on Fourier-interpolated grids 2, 4 and 8 times finer (error O(dx^2))
    g = topo.synthesise(topo.synthetic_spec(SYNTH))
    n = g.shape[0]
    estimates = []
    for k in (2, 4, 8):
        m = k * n
        big = np.zeros((m, m), dtype=complex)
        spec = np.fft.fft2(g)
        half = n // 2
        idx = np.r_[0:half, m - half:m]
        big[np.ix_(idx, idx)] = spec[np.ix_(np.r_[0:half, n - half:n], np.r_[0:half, n - half:n])]
        fine = np.fft.ifft2(big).real * (m * m) / (n * n)
        estimates.append(topo.rms_slope(fine, (1.0 / m, 1.0 / m), periodic=True))
    errors = np.abs(np.array(estimates) - 0.05)
    assert errors[-1] < 2e-5  # measured 4.3e-6
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(orders - 2.0) < 0.15), (estimates, orders)


def test_synthetic_seed_reproduces_and_the_field_is_periodic():
    a = topo.synthesise(topo.synthetic_spec(SYNTH))
    b = topo.synthesise(topo.synthetic_spec(SYNTH))
    c = topo.synthesise(topo.synthetic_spec({**SYNTH, "seed": 2}))
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.1 * np.abs(a).max()
    # band-limited trigonometric polynomial: no power above the short cut-off (an edge jump would put
    # power at every wavenumber), so the field wraps round as smoothly as it varies inside
    n = a.shape[0]
    q1 = 2 * np.pi * np.fft.fftfreq(n, d=1.0 / n)
    q = np.hypot(q1[:, None], q1[None, :])
    power = np.abs(np.fft.fft2(a)) ** 2
    assert power[q > 2 * np.pi * 32 * 1.001].sum() < 1e-24 * power.sum()
    wrap = np.concatenate([a[0] - a[-1], a[:, 0] - a[:, -1]])
    inner = np.concatenate([np.diff(a, axis=0).ravel(), np.diff(a, axis=1).ravel()])
    assert np.sqrt(np.mean(wrap**2)) < 1.3 * np.sqrt(np.mean(inner**2))
    assert np.sqrt(np.mean(wrap**2)) > 0.7 * np.sqrt(np.mean(inner**2))


def test_synthetic_through_load_surface_and_its_refusals(tmp_path):
    s = topo.load_surface({"synthetic": SYNTH}, tmp_path)
    assert s.periodic and s.pixels == (256, 256) and s.pixel_size == pytest.approx(1 / 256, rel=1e-12)
    assert s.report["rms_slope_spectral"] == pytest.approx(0.05, rel=1e-12)
    assert s.report["synthetic"]["hurst"] == 0.8
    syn = "surface.synthetic"
    _refused(rf"{syn}.short_cutoff = 0.01: at least 4 pixels", {"synthetic": {**SYNTH, "short_cutoff": 0.01}},
             tmp_path)
    both = {**SYNTH, "rms_height": 0.01}
    _refused(rf"{syn}: give exactly one of rms_height and rms_slope", {"synthetic": both}, tmp_path)
    _refused(rf"{syn}.roughness: unknown key", {"synthetic": {**SYNTH, "roughness": 1}}, tmp_path)
    _refused(rf"{syn}.hurst = 1.5", {"synthetic": {**SYNTH, "hurst": 1.5}}, tmp_path)
    _refused(rf"{syn}.long_cutoff = 0.01: longer than short_cutoff",
             {"synthetic": {**SYNTH, "long_cutoff": 0.01}}, tmp_path)
    _refused(rf"{syn}.pixels = \[256, 'a'\]", {"synthetic": {**SYNTH, "pixels": [256, "a"]}}, tmp_path)
    _refused(r"exactly one of surface.file and \[surface.synthetic\] \(both given\)",
             {"synthetic": SYNTH, "file": "x"}, tmp_path)
    _refused(r"surface.missing: not for \[surface.synthetic\]", {"synthetic": SYNTH, "missing": "fill"},
             tmp_path)


def test_importing_the_package_loads_neither_numba_nor_surface_topography():
    code = ("import sys, elastowear.topography\n"
            "print(sorted(m for m in ('numba', 'SurfaceTopography', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[2]).stdout
    assert out.strip() == "[]"


@needs_data
def test_surface_block_of_a_measured_map(tmp_path):
    s = topo.load_surface({"file": str(DATA / "matrix-3.txt"), "length_unit": "nm", "detrend": "plane"},
                          tmp_path, coarsen=2)
    r = json.loads(json.dumps(s.report))  # the summary.json block: plain JSON
    assert r["format"] == "text" and r["file_unit"] == "m" and r["length_unit"] == "nm"
    assert r["unit_factor"] == pytest.approx(1e9, rel=1e-15)
    assert r["pixels"] == [128, 128] and r["pixel_size"] == pytest.approx(10_000 / 128, rel=1e-12)
    assert r["detrend"] == "plane" and set(r["detrend_coefficients"]) == {"1", "x", "y"}
    assert r["missing"] == "refuse" and r["missing_count"] == 0
    assert r["rms_height"] == pytest.approx(float(np.std(s.heights)), rel=1e-12)
    assert 0 < r["rms_slope_central"] < r["rms_slope"]
    synthetic = json.loads(json.dumps(topo.load_surface({"synthetic": SYNTH}, tmp_path).report))
    assert synthetic["synthetic"]["pixels"] == [256, 256] and synthetic["format"] == "synthetic"
