"""Every figure of summary.json rebuilt with plain numpy from the written arrays and the scene.

Viscoelastic runs with features away from their defaults (unequal radii, apex heights, explicit positions
with the most loaded asperity off the x axis, a fatigue threshold; separate contacts, and two unequal
spheres whose contacts merge) are written to disk; the test
then recomputes, from the files and the scene alone: the per-asperity loads, areas, maximum pressures,
contact extents and friction coefficient (physics.md §3, ``mu = (1/P) sum_i (1/r_i) sum p (x - x_i) h^2``,
a cell counting for the asperity whose surface is lowest there), the moduli and dimensionless groups, the
profile's maximum, its ratio to E_long, its depth and x, the XZ plane's maximum and its position, the wear
figures from wear_curve.csv (incubation path and first layer from physics.md §6's closed forms), and
checks the API arrays and the VTK images against the files, coordinates included. Direct summation
(:func:`bem.stress.stress_at_points`, an independent method from the FFT line engine that produced the
arrays) re-evaluates the stress at the reported positions of the maxima.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import elastowear as ew
from bem.grid import PressurePatch
from bem.solver.contact import ACCEPTANCE
from bem.stress import stress_at_points

NU = 0.47
E_LONG = 2.94
C = 5.0
LAMBDAS = [0.3, 1.5, 0.06]
LOAD_ROW, VELOCITY = 0.12, 1.25
THRESHOLD, M, PATH = 0.02, 0.3, 5.0
#: (radii, positions, apex heights, load): a row of three separate contacts, and two unequal spheres
#: whose contacts merge into one region (cells counted for the lower surface)
CASES = {
    "row": ([1.0, 0.6, 1.4], [[-1.0, 0.0], [0.0, 0.0], [1.1, 0.05]], [0.0, 0.002, -0.001], LOAD_ROW),
    "merged": ([1.0, 0.6], [[-0.1, 0.03], [0.12, 0.0]], [0.0, -0.001], 0.08),
}


def _scene(case: str) -> dict:
    radii, positions, heights, load = CASES[case]
    return {
        "title": f"recompute {case}",
        "material": {"nu": NU, "E_long": E_LONG, "c": C, "lambdas": LAMBDAS},
        "asperities": {"radii": radii, "positions": positions, "heights": heights},
        "sliding": {"load": load, "velocity": VELOCITY},
        "mesh": {"cells": 16},
        "stress": {"points": 40},
        "wear": {"path": PATH, "threshold": THRESHOLD, "m": M},
        "output": {"want": ["contact", "stress_profile", "stress_xz", "wear", "vtk"]},
    }


#: The contact solve is converged to a relative 1e-8 (pipeline tol): loads sum to P to that.
SOLVER_TOL = 1e-8
#: Sums over a few hundred cells recomputed in another order: rounding.
ROUND = 1e-12


def _csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def _von_mises(s: np.ndarray) -> np.ndarray:
    xx, yy, zz, xy, yz, zx = np.moveaxis(s, -1, 0)
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (xy**2 + yz**2 + zx**2))


def _hertz(load: float, r: float, e_star: float) -> dict[str, float]:
    a = (3.0 * load * r / (4.0 * e_star)) ** (1.0 / 3.0)
    return {"a": a, "p0": 3.0 * load / (2.0 * np.pi * a * a), "approach": a * a / r}


@pytest.mark.parametrize("case", list(CASES))
def test_every_summary_figure_recomputed_from_the_files(tmp_path, case):
    out = tmp_path / "run"
    res = ew.run(_scene(case), out=out, progress=False)
    s = json.loads((out / "summary.json").read_text())
    assert s == res.summary
    r_list, p_list, h_list, LOAD = CASES[case]
    radii, centres, heights = np.array(r_list), np.array(p_list), np.array(h_list)
    n = len(radii)

    # -- derived: moduli and groups (physics.md §2, c-shorthand: c_eff = c) --------------------------
    d = s["derived"]
    r_mean = radii.mean()
    g_long = E_LONG / (2.0 * (1.0 + NU))
    kappa = sum(t["k"] * t["lambda"] for t in d["creep"])
    assert [t["lambda"] for t in d["creep"]] == pytest.approx(LAMBDAS, rel=ROUND)
    assert 1.0 + kappa == pytest.approx(C, rel=ROUND)
    assert d["c_eff"] == pytest.approx(C, rel=ROUND)
    assert d["E"] == pytest.approx(C * E_LONG, rel=ROUND)
    assert d["E_long"] == pytest.approx(E_LONG, rel=ROUND)
    assert d["G_long"] == pytest.approx(g_long, rel=ROUND)
    assert d["P_prime"] == pytest.approx(LOAD / (g_long * r_mean**2), rel=ROUND)
    assert d["V_prime"] == pytest.approx(VELOCITY / r_mean, rel=ROUND)
    hl = _hertz(LOAD / n, r_mean, E_LONG / (1 - NU**2))
    hi = _hertz(LOAD / n, r_mean, C * E_LONG / (1 - NU**2))
    for k in ("a", "p0", "approach"):
        assert d["hertz_long"][k] == pytest.approx(hl[k], rel=ROUND)
        assert d["hertz_instantaneous"][k] == pytest.approx(hi[k], rel=ROUND)
    assert d["deborah"] == pytest.approx([VELOCITY * lam / hl["a"] for lam in LAMBDAS], rel=ROUND)
    L_prime = (centres[:, 0].max() - centres[:, 0].min()) / ((n - 1) * r_mean)
    assert d["spacing_ratio"] == pytest.approx(L_prime, rel=ROUND)

    # -- contact from pressure.npz and the geometry --------------------------------------------------
    npz = np.load(out / "pressure.npz")
    h = float(npz["h"])
    np.testing.assert_array_equal(npz["centres"], centres)
    n_regions = sum(1 for k in npz.files if k.startswith("p_"))
    if case == "merged":
        assert n_regions == 1 and sorted(npz["members_0"]) == [0, 1]  # one region holds both contacts
    X, Y, P, Mem = [], [], [], []
    for q in range(n_regions):
        x, y, p = npz[f"x_{q}"], npz[f"y_{q}"], npz[f"p_{q}"]
        assert p.shape == (len(x), len(y))
        np.testing.assert_allclose(np.diff(x), h, rtol=1e-9)
        np.testing.assert_allclose(np.diff(y), h, rtol=1e-9)
        # cell centres on the solver's common lattice, anchored at the mean of the asperity centres
        fx, fy = (x - centres[:, 0].mean()) / h, (y - centres[:, 1].mean()) / h
        np.testing.assert_allclose(fx, np.rint(fx), atol=1e-9, rtol=0)
        np.testing.assert_allclose(fy, np.rint(fy), atol=1e-9, rtol=0)
        xx, yy = np.meshgrid(x, y, indexing="ij")
        X.append(xx.ravel()), Y.append(yy.ravel()), P.append(p.ravel())
        Mem.append(np.full(p.size, q))
    X, Y, P = np.concatenate(X), np.concatenate(Y), np.concatenate(P)
    assert np.all(P >= 0.0)
    # the rigid surface of asperity i, apex at height heights[i] above the datum: lowest one owns the cell
    f = ((X[:, None] - centres[None, :, 0]) ** 2 + (Y[:, None] - centres[None, :, 1]) ** 2) / (2 * radii)
    owner = np.argmin(f - heights[None, :], axis=1)
    c = s["contact"]
    assert c["cell_size"] == h
    assert P.sum() * h * h == pytest.approx(LOAD, rel=10 * SOLVER_TOL)  # measured 7.2e-10
    mu = 0.0
    for i, a in enumerate(c["asperities"]):
        mine = owner == i
        # the centre, moved to the lattice frame and back (rounding of the lattice origin)
        assert (a["x"], a["y"]) == pytest.approx((centres[i, 0], centres[i, 1]), rel=0, abs=1e-12)
        assert a["load"] == pytest.approx(P[mine].sum() * h * h, rel=ROUND)
        assert a["contact_area"] == pytest.approx(np.count_nonzero(P[mine] > 0) * h * h, rel=ROUND)
        assert a["max_pressure"] == P[mine].max()
        mu += (P[mine] * (X[mine] - centres[i, 0])).sum() * h * h / radii[i]
        # extent on the row through the centre: beyond the last loaded cell by the p^2-linear extrapolation
        oy = centres[:, 1].mean()
        row = mine & np.isclose(Y, oy + h * np.rint((centres[i, 1] - oy) / h), atol=1e-9 * h) & (P > 0)
        xs, ps = X[row], P[row]
        order = np.argsort(xs)
        xs, ps = xs[order], ps[order]
        for edge, k, j, step in (("x_min", 0, 1, -1), ("x_max", -1, -2, +1)):
            frac = ps[k] ** 2 / (ps[j] ** 2 - ps[k] ** 2) if ps[j] > ps[k] else 0.0
            assert a[edge] == pytest.approx(xs[k] + step * h * min(max(frac, 0.0), 1.0), rel=ROUND, abs=ROUND)
    mu /= LOAD
    assert c["friction_coefficient"] == pytest.approx(mu, rel=1e-10)
    assert mu > 0.0  # viscoelastic sliding in +x: the pressure leans forward
    assert c["max_pressure"] == P.max()
    assert c["contact_area"] == pytest.approx(np.count_nonzero(P > 0) * h * h, rel=ROUND)
    assert c["converged"] and c["residual"] <= ACCEPTANCE * SOLVER_TOL

    # pressure.csv: the row through each centre, from the npz
    pc = _csv(out / "pressure.csv")
    for i in range(n):
        sel = pc["asperity"] == i
        q = [q for q in range(n_regions) if i in npz[f"members_{q}"]][0]
        j = int(np.argmin(np.abs(npz[f"y_{q}"] - centres[i, 1])))
        np.testing.assert_array_equal(pc["x"][sel], npz[f"x_{q}"])
        np.testing.assert_array_equal(pc["y"][sel], npz[f"y_{q}"][j])
        np.testing.assert_array_equal(pc["p"][sel], npz[f"p_{q}"][:, j])

    # asperity_loads.csv: the scene's radii and heights, the loads and their shares of P
    al = _csv(out / "asperity_loads.csv")
    np.testing.assert_array_equal(al["radius"], radii)
    np.testing.assert_array_equal(al["height"], heights)
    for k in ("load", "contact_area", "max_pressure", "x_min", "x_max", "x", "y"):
        np.testing.assert_array_equal(al[k], [a[k] for a in c["asperities"]])
    np.testing.assert_allclose(al["load_share"], al["load"] / LOAD, rtol=ROUND)

    # -- stress profile --------------------------------------------------------------------------------
    loads = np.array([a["load"] for a in c["asperities"]])
    track = centres[int(np.argmax(loads)), 1]
    assert track != 0.0  # the scene puts the most loaded asperity off the axis
    st = s["stress"]
    assert st["track"] == track
    prof = _csv(out / "stress_profile.csv")
    z, sp = prof["depth"], prof["sigma_p"]
    np.testing.assert_allclose(prof["sigma_tilde"], sp / E_LONG, rtol=ROUND)
    k = int(np.argmax(sp))
    assert 0 < k < len(z) - 1
    assert st["max_reduced_stress"] >= sp[k] * (1 - ROUND)
    assert st["max_reduced_stress_over_E_long"] == pytest.approx(st["max_reduced_stress"] / E_LONG, rel=ROUND)
    assert z[k - 1] <= st["depth_of_max"] <= z[k + 1]
    assert st["depth_range"] == [z[0], z[-1]] and st["points"] == len(z)
    patches = [PressurePatch(float(npz[f"x_{q}"][0]), float(npz[f"y_{q}"][0]), h, npz[f"p_{q}"])
               for q in range(n_regions)]
    # the profile's samples: direct summation at (x_of_max, track, depth) gives the same von Mises, and
    # nothing larger a cell to either side (the maximum over x is where the file says)
    pts = np.column_stack([prof["x_of_max"], np.full(len(z), track), z])[1:]
    direct = _von_mises(stress_at_points(patches, NU, pts))
    np.testing.assert_allclose(direct, sp[1:], rtol=1e-9)
    for dx in (-h, h):
        side = _von_mises(stress_at_points(patches, NU, pts + [dx, 0.0, 0.0]))
        assert np.all(side <= sp[1:] * (1 + 1e-9))
    at_max = _von_mises(stress_at_points(patches, NU, [[st["x_of_max"], track, st["depth_of_max"]]]))[0]
    assert at_max == pytest.approx(st["max_reduced_stress"], rel=1e-9)

    # -- XZ plane --------------------------------------------------------------------------------------
    sx = s["stress_xz"]
    xz = res.stress_xz
    x, zz, stress, vm = xz["x"], xz["z"], xz["stress"], xz["von_mises"]
    np.testing.assert_allclose(vm, _von_mises(stress), rtol=ROUND, atol=ROUND * vm.max())
    i, kk = np.unravel_index(np.argmax(vm), vm.shape)
    assert sx["max_reduced_stress"] >= vm[i, kk] * (1 - ROUND)
    assert sx["max_reduced_stress_over_E_long"] == pytest.approx(sx["max_reduced_stress"] / E_LONG, rel=ROUND)
    assert x[i - 1] <= sx["x_of_max"] <= x[i + 1]
    assert zz[kk - 1] <= sx["depth_of_max"] <= zz[kk + 1]
    assert sx["track"] == track and sx["shape"] == [len(x), len(zz)]
    assert sx["x_range"] == [x[0], x[-1]] and sx["depth_range"] == [zz[0], zz[-1]]
    fx = (x - centres[:, 0].mean()) / h  # on lattice cell centres (anchored at the centres' mean)
    np.testing.assert_allclose(fx, np.rint(fx), atol=1e-9, rtol=0)
    # the plane's arrays sit where their coordinates say: direct summation at sampled points
    sel = [(i, kk), (0, len(zz) // 2), (len(x) // 3, 5), (len(x) - 1, len(zz) - 1)]
    pts = np.array([[x[a], track, zz[b]] for a, b in sel])
    direct = stress_at_points(patches, NU, pts)
    for (a, b), ds in zip(sel, direct, strict=True):
        np.testing.assert_allclose(stress[a, b], ds, rtol=1e-12, atol=1e-12 * vm.max())
    at_max = _von_mises(stress_at_points(patches, NU, [[sx["x_of_max"], track, sx["depth_of_max"]]]))[0]
    assert at_max == pytest.approx(sx["max_reduced_stress"], rel=1e-9)

    # -- wear from wear_curve.csv and the profile --------------------------------------------------
    w = s["wear"]
    wc = _csv(out / "wear_curve.csv")
    S, hw = wc["path"], wc["wear"]
    assert S[0] == 0.0 and hw[0] == 0.0 and S[-1] == pytest.approx(PATH, rel=ROUND)
    assert np.all(np.diff(S) >= 0) and np.all(np.diff(hw) >= 0)
    first = int(np.flatnonzero(hw > 0)[0])
    s_max = sp.max() / E_LONG
    # physics.md §6 with a threshold: S'* = L' (1 - Q0) / (max sigma~ - th)^m, first layer at the max
    s_star = L_prime / (s_max - THRESHOLD) ** M
    assert S[first] == pytest.approx(w["incubation_path"], rel=ROUND)
    assert w["incubation_path"] == pytest.approx(s_star, rel=ROUND)
    assert hw[first] - hw[first - 1] == pytest.approx(w["first_layer_thickness"], rel=ROUND)
    # the kinetics run on the sampled profile: the first layer is the sampled depth of its maximum, within
    # one sample spacing of the refined depth of the summary
    assert w["first_layer_thickness"] == pytest.approx(z[k], rel=ROUND)
    # failures: every curve point after the start except the end; a delamination is two points at one
    # path (keep the depth after it); the late rate is the secant over the last quarter of the path
    fail_s, fail_h = S[1:-1], hw[1:-1]
    keep = np.append(fail_s[1:] != fail_s[:-1], True)
    fail_s, fail_h = fail_s[keep], fail_h[keep]
    late = fail_s >= 0.75 * PATH
    rate = (fail_h[late][-1] - fail_h[late][0]) / (fail_s[late][-1] - fail_s[late][0])
    assert w["steady_rate"] == pytest.approx(rate, rel=1e-12)
    # delaminations in events are the jumps of the curve
    jumps = [(S[j], hw[j]) for j in range(1, len(S)) if S[j] == S[j - 1] and hw[j] > hw[j - 1]]
    dela = [(e["path"], e["depth"]) for e in w["events"] if e["kind"] == "delamination"]
    assert len(dela) == len(jumps) >= 1
    np.testing.assert_allclose(np.array(dela), np.array(jumps), rtol=1e-12)
    # the damaged zone ends where the profile falls to the threshold: between the bracketing samples
    below = np.flatnonzero((sp[:-1] / E_LONG > THRESHOLD) & (sp[1:] / E_LONG <= THRESHOLD))[-1]
    assert z[below] <= w["damaged_depth"] <= z[below + 1]
    # the window estimate: int (sigma~ - th)_+^m dzeta / L', trapezoid on the samples; its error is
    # estimated by the same rule on every other sample (order 1 at the threshold's (zeta_th - zeta)^m end)
    exc = np.clip(sp / E_LONG - THRESHOLD, 0.0, None) ** M
    fine = np.trapezoid(exc, z) / L_prime
    coarse = np.trapezoid(exc[::2], z[::2]) / L_prime
    assert w["steady_rate_estimate"] == pytest.approx(fine, abs=2 * abs(fine - coarse))

    # -- API arrays against the files ----------------------------------------------------------------
    img = res.pressure
    px, py = res.pressure_x, res.pressure_y
    for q in range(n_regions):
        ix = np.rint((npz[f"x_{q}"] - px[0]) / h).astype(int)
        iy = np.rint((npz[f"y_{q}"] - py[0]) / h).astype(int)
        np.testing.assert_allclose(px[ix], npz[f"x_{q}"], atol=1e-9 * h, rtol=0)
        np.testing.assert_allclose(py[iy], npz[f"y_{q}"], atol=1e-9 * h, rtol=0)
        np.testing.assert_array_equal(img[np.ix_(ix, iy)], npz[f"p_{q}"])
    assert img.sum() == pytest.approx(P.sum(), rel=ROUND)
    for k in ("depth", "sigma_tilde", "x_of_max", "sigma_p"):
        np.testing.assert_array_equal(res.profile[k], prof[k])
    np.testing.assert_array_equal(res.wear_curve["path"], S)
    np.testing.assert_array_equal(res.wear_curve["wear"], hw)

    # -- VTK images against the API arrays, coordinates included ---------------------------------------
    pv = pytest.importorskip("pyvista")
    vx = pv.read(out / "stress_xz.vti")
    pts = np.asarray(vx.points)
    order = np.lexsort((pts[:, 0], -pts[:, 2]))  # by depth, then x
    pts = pts[order]
    gx, gz = np.meshgrid(x, zz, indexing="xy")
    np.testing.assert_allclose(pts[:, 0], gx.ravel(), atol=1e-9 * h, rtol=0)
    np.testing.assert_allclose(-pts[:, 2], gz.ravel(), atol=1e-9 * zz[-1], rtol=0)
    np.testing.assert_allclose(pts[:, 1], track, atol=1e-12, rtol=0)  # the plane lies on the track
    for k, name in enumerate(("sigma_xx", "sigma_yy", "sigma_zz", "sigma_xy", "sigma_yz", "sigma_zx")):
        np.testing.assert_allclose(np.asarray(vx.point_data[name])[order], stress[:, :, k].T.ravel(),
                                   rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.asarray(vx.point_data["von_mises"])[order], vm.T.ravel(), rtol=1e-12)
    vp = pv.read(out / "pressure.vti")
    cc = np.asarray(vp.cell_centers().points)
    pvals = np.asarray(vp.cell_data["pressure"])
    onto = {(round(a / h), round(b / h)): v for a, b, v in zip(cc[:, 0], cc[:, 1], pvals, strict=True)}
    for xq, yq, pq in zip(X, Y, P, strict=True):
        assert onto[(round(xq / h), round(yq / h))] == pytest.approx(pq, rel=1e-12, abs=1e-300)
    assert pvals.sum() == pytest.approx(P.sum(), rel=ROUND)
