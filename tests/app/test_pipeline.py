"""The run pipeline: stage selection, summary contract, data safety, and the real end-to-end run."""

from __future__ import annotations

import json
import os
from types import SimpleNamespace

import numpy as np
import pytest
import pyvista as pv
from scipy.optimize import minimize_scalar

import bem.solver.contact
from bem.grid import PressurePatch
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact
from bem.stress import reduced_stress_profile, refine_profile_peak
from elastowear import catalog as presets
from elastowear import cli, pipeline
from elastowear.output.files import NumericalError
from elastowear.pipeline import plan_stages, run_scene
from elastowear.scene import derived, load_scene
from validation.cases import hertz_axis_von_mises
from validation.checks import SAFETY, richardson

SUMMARY_KEYS = {"scene", "derived", "contact", "stress", "wear", "timing", "versions"}
CONTACT_KEYS = {"approach", "max_pressure", "contact_area", "friction_coefficient", "asperities",
                "iterations", "residual", "converged"}
ASPERITY_KEYS = {"x", "y", "load", "contact_area", "max_pressure", "x_min", "x_max"}
STRESS_KEYS = {"max_reduced_stress", "max_reduced_stress_over_E_long", "depth_of_max", "x_of_max"}
WEAR_KEYS = {"incubation_path", "first_layer_thickness", "steady_rate", "steady_rate_estimate", "events"}
DERIVED_KEYS = {"c_eff", "E", "E_long", "G_long", "P_prime", "V_prime", "deborah", "hertz_long",
                "hertz_instantaneous"}


def strict_json(path) -> dict:
    def reject(c):
        raise AssertionError(f"non-strict JSON constant {c}")

    return json.loads(path.read_text(), parse_constant=reject)


class FakeSolution:
    """Hertz pressure per asperity with the ContactSolution interface the pipeline uses."""

    def __init__(self, material, radius, centres, load, h_cells=8, poison=None):
        radius = float(np.mean(radius))
        hz = Hertz(load / len(centres), radius, material.E_star_long)
        self.h = 2 * hz.a / h_cells
        self.patches, self.asperities = [], []
        for cx, cy in centres:
            i0, j0 = round((cx - 1.3 * hz.a) / self.h), round((cy - 1.3 * hz.a) / self.h)
            n = int(2.6 * hz.a / self.h) + 1
            x, y = (i0 + np.arange(n)) * self.h, (j0 + np.arange(n)) * self.h
            p = hz.pressure(np.hypot(x[:, None] - cx, y[None, :] - cy))
            if poison is not None:
                p[0, 0] = poison
            self.patches.append(PressurePatch(i0 * self.h, j0 * self.h, self.h, p))
            self.asperities.append({"x": cx, "y": cy, "load": load / len(centres),
                                    "contact_area": np.pi * hz.a**2, "max_pressure": hz.p0,
                                    "x_min": cx - hz.a, "x_max": cx + hz.a})
        self.plan = SimpleNamespace(regions=[SimpleNamespace(members=(i,)) for i in range(len(centres))])

    def owners(self):
        return [np.full(p.p.shape, i) for i, p in enumerate(self.patches)]

    def to_summary(self):
        return {"approach": 0.1, "max_pressure": max(a["max_pressure"] for a in self.asperities),
                "contact_area": sum(a["contact_area"] for a in self.asperities), "friction_coefficient": 0.0,
                "asperities": self.asperities, "iterations": 1, "residual": 0.0, "converged": True}


@pytest.fixture
def fake_contact(monkeypatch):
    """Replace the contact solver; returns a dict to set ``poison`` (a pressure value) or ``raise``."""
    control: dict = {}

    def solve(material, radius, centres, load, velocity, cells=48, method="fast", tol=1e-8, progress=None,
              heights=None):
        if "raise" in control:
            raise control["raise"]
        progress(1, 1e-3, 10)
        return FakeSolution(material, radius, centres, load, poison=control.get("poison"))

    monkeypatch.setattr(bem.solver.contact, "solve_contact", solve)
    return control


def leftovers(parent) -> list[str]:
    return [p for p in os.listdir(parent) if ".partial-" in p]


def test_plan_stages():
    assert plan_stages([]) == []
    assert plan_stages(["wear"]) == ["contact", "stress_profile", "wear"]
    assert plan_stages(["vtk"]) == ["contact", "vtk"]
    assert plan_stages(["plots", "stress_xz"]) == ["contact", "stress_xz", "plots"]
    assert plan_stages(list(pipeline.WANT_NAMES)) == list(pipeline.WANT_NAMES)


def test_nothing_wanted_writes_derived_only(tmp_path):
    scene = presets.load("fig2", ["output.want=[]"])
    s = run_scene(scene, tmp_path / "out", progress=False)
    assert sorted(os.listdir(tmp_path / "out")) == ["summary.json"]
    on_disk = strict_json(tmp_path / "out" / "summary.json")
    assert SUMMARY_KEYS <= set(on_disk) and on_disk["contact"] is None and on_disk["wear"] is None
    assert DERIVED_KEYS <= set(on_disk["derived"])
    assert on_disk["derived"] == json.loads(json.dumps(derived(scene)))
    assert load_scene(on_disk["scene"]) == scene
    assert {"python", "numpy", "scipy", "numba", "pydantic", "pyvista", "matplotlib"} <= set(s["versions"])
    assert on_disk["timing"]["total"] >= 0.0


def test_only_wanted_stages_run(tmp_path, fake_contact, monkeypatch):
    def boom(*a, **k):
        raise AssertionError("stage not asked for was computed")

    for name in ("_stage_stress_profile", "_stage_stress_xz", "_stage_wear"):
        monkeypatch.setattr(pipeline, name, boom)
    scene = presets.load("fig2", ['output.want=["vtk", "plots"]'])
    s = run_scene(scene, tmp_path / "out", progress=False)
    files = sorted(os.listdir(tmp_path / "out"))
    assert files == sorted(["pressure.npz", "pressure.csv", "asperity_loads.csv", "pressure.vti",
                            "pressure_map.png", "summary.json"])
    assert sorted(s["files"]) == files
    assert CONTACT_KEYS <= set(s["contact"]) and s["stress"] is None and s["stress_xz"] is None
    assert set(s["timing"]) == {"contact", "vtk", "plots", "total"}
    img = pv.read(tmp_path / "out" / "pressure.vti")
    assert img.cell_data["pressure"].max() == pytest.approx(s["contact"]["max_pressure"], rel=1e-12)


def test_non_finite_result_is_a_numerical_failure(tmp_path, fake_contact, capsys):
    fake_contact["poison"] = np.nan
    with pytest.raises(NumericalError, match=r"contact\.pressure\[0\] is not finite"):
        run_scene(presets.load("single"), tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists() and not leftovers(tmp_path)
    rc = cli.main(["run", "single", "--out", str(tmp_path / "out2")])
    err = capsys.readouterr().err
    assert rc == 1 and "numerical failure" in err and "contact.pressure[0]" in err
    assert not (tmp_path / "out2").exists()


def test_contact_error_exits_1(tmp_path, fake_contact, capsys):
    fake_contact["raise"] = bem.solver.contact.ContactError("did not converge", 1e-2, 200)
    rc = cli.main(["run", "single", "--out", str(tmp_path / "out")])
    assert rc == 1 and "did not converge" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_interrupted_run_leaves_no_summary(tmp_path, fake_contact, capsys):
    fake_contact["raise"] = KeyboardInterrupt()
    rc = cli.main(["run", "single", "--out", str(tmp_path / "out")])
    assert rc == 130 and "interrupted" in capsys.readouterr().err
    assert not (tmp_path / "out").exists() and not leftovers(tmp_path)
    assert not list(tmp_path.rglob("summary.json"))


def test_interrupted_forced_rerun_keeps_the_old_result(tmp_path, fake_contact):
    out = tmp_path / "out"
    run_scene(presets.load("single", ['output.want=["contact"]']), out, progress=False)
    before = (out / "summary.json").read_text()
    fake_contact["raise"] = KeyboardInterrupt()
    with pytest.raises(KeyboardInterrupt):
        run_scene(presets.load("single"), out, force=True, progress=False)
    assert (out / "summary.json").read_text() == before and not leftovers(tmp_path)


# -- the real thing ----------------------------------------------------------------------------------------
def test_end_to_end_single_sphere(tmp_path):
    """All stages on the elastic single sphere with the real solver, stress and kinetics."""
    out = tmp_path / "single"
    s = run_scene(presets.load("single", ["mesh.cells=24", "stress.points=80"]), out, progress=False)
    files = set(os.listdir(out))
    assert files == {"summary.json", "pressure.npz", "pressure.csv", "asperity_loads.csv",
                     "stress_profile.csv", "wear_curve.csv", "pressure.vti", "stress_xz.vti",
                     "pressure_map.png", "stress_xz.png", "stress_profile.png", "wear_curve.png"}
    on_disk = strict_json(out / "summary.json")
    assert SUMMARY_KEYS <= set(on_disk)
    assert CONTACT_KEYS <= set(on_disk["contact"]) and on_disk["contact"]["converged"] is True
    assert ASPERITY_KEYS <= set(on_disk["contact"]["asperities"][0])
    assert STRESS_KEYS <= set(on_disk["stress"]) and WEAR_KEYS <= set(on_disk["wear"])
    assert on_disk["scene"]["stress"]["points"] == 80
    prof = np.genfromtxt(out / "stress_profile.csv", delimiter=",", names=True)
    assert prof.dtype.names[:3] == ("depth", "sigma_tilde", "x_of_max") and len(prof) == 80
    # Guards against: a stage error of a few per cent (e.g. the profile at nu = 0.5: -2.3 %) passing 5 %/10 %.
    # The pipeline's maximum is the library's: the same solve and profile at the same depths (identical up
    # to rounding), so that a stage error (wrong nu, depths, patches) cannot hide in a tolerance.
    # Hertz (physics.md §5: the maximum, 0.5452 p0 at 0.5377 a for nu = 0.47, is on the axis): the closed
    # form's maximum is the reference, so only the BEM discretisation error remains. Its bound: SAFETY (2)
    # x the Richardson estimate |q_24 - q_12| / (2^1.5 - 1) at the order 1.5 of the axis maximum
    # (validation/elastic.py), from 12- and 24-cell solves of the same scene.
    scene = presets.load("single")
    mat = scene.material.build()
    hz = Hertz(scene.sliding.load, scene.asperities.radius, mat.E_star_long)
    # the summary's maximum is refined between the sampled depths (bem.stress.refine_profile_peak): the
    # reference is the closed form's continuous maximum on the axis
    ref = minimize_scalar(lambda z: -hertz_axis_von_mises(hz, mat.nu, np.array([z]))[0],
                          bounds=(0.3 * hz.a, 0.8 * hz.a), method="bounded", options={"xatol": 1e-12})
    exact, z_exact = -float(ref.fun), float(ref.x)
    peaks = {}
    for c in (12, 24):
        sol = solve_contact(mat, scene.asperities.radius, scene.asperities.centres(), scene.sliding.load,
                            scene.sliding.velocity, cells=c)
        samples = reduced_stress_profile(sol.patches, mat.nu, prof["depth"]).sigma_max
        peaks[c] = refine_profile_peak(sol.patches, mat.nu, prof["depth"], samples)
    q12, q24 = peaks[12].stress, peaks[24].stress
    assert s["stress"]["max_reduced_stress"] == pytest.approx(q24, rel=1e-12)
    assert s["stress"]["depth_of_max"] == pytest.approx(peaks[24].depth, rel=1e-12)
    tol = SAFETY * richardson(q24, q12, 1.5)
    # bounds from the Richardson estimate (SAFETY x): measured 0.065 x (stress) and 0.12 x (depth)
    assert abs(q24 - exact) <= tol, (q24 / exact - 1, tol / exact)
    # the depth, by the same rule at its own order (measured 1.5 between 12 and 24 cells)
    z12, z24 = peaks[12].depth, peaks[24].depth
    assert abs(z24 - z_exact) <= SAFETY * richardson(z24, z12, 1.5), (z24 / z_exact - 1)
    assert prof["sigma_p"].max() <= s["stress"]["max_reduced_stress"]
    curve = np.genfromtxt(out / "wear_curve.csv", delimiter=",", names=True)
    assert curve.dtype.names == ("path", "wear") and curve["path"][-1] == pytest.approx(10.0, rel=1e-12)
    img = pv.read(out / "stress_xz.vti")
    assert {"sigma_xx", "sigma_zz", "von_mises", "depth"} <= set(img.point_data)
    assert np.isfinite(img.point_data["von_mises"]).all()
    assert img.bounds[5] == pytest.approx(0.0) and img.bounds[4] < 0.0  # z = -depth


def test_xz_plane_without_profile(tmp_path):
    """stress_xz alone: no profile or wear computed; the plane goes to stress.depth."""
    out = tmp_path / "xz"
    s = run_scene(presets.load("single", ["mesh.cells=16", "stress.depth=0.5",
                                          'output.want=["stress_xz", "vtk"]']), out, progress=False)
    assert s["stress"] is None and s["wear"] is None
    assert s["stress_xz"]["depth_range"] == [0.0, 0.5]
    assert sorted(os.listdir(out)) == ["asperity_loads.csv", "pressure.csv", "pressure.npz", "pressure.vti",
                                       "stress_xz.vti", "summary.json"]
    img = pv.read(out / "stress_xz.vti")
    assert img.bounds[4] == pytest.approx(-0.5, rel=1e-12)
    # the summary's maximum is refined between the plane's depths: at or above the plane's largest value, by
    # a second-order amount in the depth spacing (measured 5e-5)
    vm_max = float(img.point_data["von_mises"].max())
    assert vm_max <= s["stress_xz"]["max_reduced_stress"] <= vm_max * (1 + 2.5e-4)
    # On the surface at the centre cell (its centre is a plane point at z = 0, where a piecewise-constant
    # pressure gives sigma_zz = -p exactly; tension positive): the identity to rounding (before: 5 %).
    n = int(np.argmin(np.linalg.norm(img.points - [0.0, 0.0, 0.0], axis=1)))
    assert np.linalg.norm(img.points[n]) < 1e-12
    assert img.point_data["sigma_zz"][n] == pytest.approx(-s["contact"]["max_pressure"], rel=1e-12)


def test_a_layers_plane_and_profile_end_at_its_base_and_peak_at_their_largest_sample(tmp_path):
    """A layer (coating_t2) asked for stresses far below its thickness: the profile and the XZ plane stop
    at the base (the layer's solution holds only above it), and their maxima are their largest samples,
    at that sample's depth and x (a layer's Fourier solution is evaluated on the lattice only)."""
    out = tmp_path / "layer"
    s = run_scene(presets.load("coating_t2", ["mesh.cells=12", "stress.depth=20.0", "stress.points=60",
                                              'output.want=["stress_profile", "stress_xz", "vtk"]']),
                  out, progress=False)
    t = s["scene"]["material"]["thickness"]
    assert t < 20.0
    xz, st = s["stress_xz"], s["stress"]
    assert xz["depth_range"] == [0.0, pytest.approx(t, rel=1e-12)]
    img = pv.read(out / "stress_xz.vti")
    assert img.bounds[4] == pytest.approx(-t, rel=1e-12)
    vm = np.asarray(img.point_data["von_mises"])
    k = int(np.argmax(vm))
    assert xz["max_reduced_stress"] == pytest.approx(float(vm[k]), rel=1e-12)
    assert xz["depth_of_max"] == pytest.approx(-float(img.points[k][2]), rel=1e-12)
    assert xz["x_of_max"] == pytest.approx(float(img.points[k][0]), rel=1e-12)
    prof = np.genfromtxt(out / "stress_profile.csv", delimiter=",", names=True)
    assert prof["depth"][-1] == pytest.approx(t, rel=1e-12)
    j = int(np.argmax(prof["sigma_p"]))
    assert 0.0 < j < len(prof) - 1  # a subsurface maximum inside the layer
    assert st["max_reduced_stress"] == pytest.approx(prof["sigma_p"][j], rel=1e-12)
    assert st["depth_of_max"] == pytest.approx(prof["depth"][j], rel=1e-12)
