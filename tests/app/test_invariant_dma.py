"""DMA master curves: row order does not matter, and the fit's misfit is recomputed and bounded.

* The same curve written in ascending, descending and shuffled frequency order gives the same Prony
  series (the reader sorts; the fit sees identical arrays, so the series agree exactly).
* ``derived.dma_fit.misfit`` holds the largest relative errors in E' and E'' of the fitted series at the
  file's frequencies; the test recomputes them from ``derived.relaxation``'s series with the complex
  modulus ``E*(w) = E_inf + sum_i E_i i w tau_i / (1 + i w tau_i)`` (not the fitter's real/imaginary
  split).
* Above ``material.dma_max_misfit`` (default 0.05) the scene is refused, exit status 2, naming the file,
  the misfit and the key: a curve a relaxation series cannot follow (E' falling with frequency) would
  otherwise run as a different material. A misfit equal to the bound is accepted.
* A series too stiff for a creep form (E(0)/E_inf above 1e12) is refused naming where it came from: the
  DMA file, or "(the series)" for ``material.relaxation``.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import tomli_w

from bem.material.prony import RelaxationSeries, RelaxationTerm
from elastowear import cli
from elastowear.scene import SceneError, derived, load_scene

SERIES = RelaxationSeries(2.94, tuple(RelaxationTerm(e, t) for e, t in
                                      [(1.0, 3e-4), (2.0, 3e-3), (3.0, 3e-2), (2.0, 0.3), (1.0, 3.0)]))
FREQ_HZ = np.logspace(-3, 4, 36)


def _write(path, freq, storage, loss) -> str:
    cols = (np.asarray(a, float).tolist() for a in (freq, storage, loss))
    rows = [f"{f!r},{s!r},{lo!r}" for f, s, lo in zip(*cols, strict=True)]
    path.write_text("frequency [Hz],E_storage,E_loss\n" + "\n".join(rows) + "\n")
    return str(path)


def _curve():
    e = SERIES.complex_modulus(2 * np.pi * FREQ_HZ)
    return FREQ_HZ, e.real, e.imag


def _fitted(path: str):
    d = derived(load_scene({"material": {"dma": path}, "asperities": {"count": 1},
                            "sliding": {"load": 0.04, "velocity": 0.5}, "mesh": {"cells": 8},
                            "output": {"want": ["contact"]}}))
    return d["relaxation"], d["dma_fit"]


@pytest.mark.parametrize("order", ["descending", "shuffled"])
def test_row_order_gives_the_same_series(tmp_path, order):
    f, s, lo = _curve()
    base, _ = _fitted(_write(tmp_path / "up.csv", f, s, lo))
    idx = np.arange(len(f))[::-1] if order == "descending" else np.random.default_rng(3).permutation(len(f))
    other, fit = _fitted(_write(tmp_path / "other.csv", f[idx], s[idx], lo[idx]))
    assert other == base
    assert fit["omega_range"] == pytest.approx([2 * np.pi * f[0], 2 * np.pi * f[-1]], rel=1e-15)


def test_misfit_recomputed_from_the_fitted_series(tmp_path):
    f, s, lo = _curve()
    rng = np.random.default_rng(5)
    noisy = (s * (1 + 0.01 * rng.standard_normal(len(f))), lo * (1 + 0.01 * rng.standard_normal(len(f))))
    rel, fit = _fitted(_write(tmp_path / "m.csv", f, *noisy))
    w = 2 * np.pi * f
    e_i = np.array([t["E"] for t in rel["terms"]])
    tau = np.array([t["tau"] for t in rel["terms"]])
    iwt = 1j * w[:, None] * tau[None, :]
    model = rel["E_inf"] + (e_i * iwt / (1 + iwt)).sum(axis=1)
    e_s = np.max(np.abs(model.real / noisy[0] - 1))
    e_l = np.max(np.abs(model.imag / noisy[1] - 1))
    m = fit["misfit"]
    # the same sums in another order and form: rounding of ~10 terms of O(1)
    assert m["storage_max_rel_error"] == pytest.approx(e_s, rel=1e-9)
    assert m["loss_max_rel_error"] == pytest.approx(e_l, rel=1e-9)
    assert m["max_rel_error"] == pytest.approx(max(e_s, e_l), rel=1e-9) and m["bound"] == 0.05
    # 1 % noise: the fit leaves errors of the noise's order, below the bound
    assert 0.005 < m["max_rel_error"] < 0.05
    assert fit["storage_max_rel_error"] == pytest.approx(e_s, rel=1e-9)


def _scene_file(tmp_path, dma: str, **material) -> str:
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps({"material": {"dma": dma, **material}, "asperities": {"count": 1},
                                   "sliding": {"load": 0.04, "velocity": 0.5}, "mesh": {"cells": 8},
                                   "output": {"want": ["contact"]}}))
    return str(path)


def test_a_curve_no_series_can_follow_is_refused(tmp_path, capsys):
    f, s, lo = _curve()
    bad = _write(tmp_path / "falling.csv", f, s[::-1].copy(), lo)  # E' falling with frequency
    rc = cli.main(["run", _scene_file(tmp_path, bad), "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "falling.csv" in err and "material.dma_max_misfit = 0.05" in err, err
    shown = float(re.search(r"misses the data by ([0-9.e+-]+) %", err).group(1)) / 100
    assert shown > 0.05
    assert not (tmp_path / "out").exists()
    # the bound is a key: raised above the misfit, the same curve is accepted and reports that misfit
    rel, fit = _fitted_with(bad, dma_max_misfit=10.0)
    assert fit["misfit"]["max_rel_error"] == pytest.approx(shown, rel=1e-2)  # 3 digits; measured 4.9e-4
    assert fit["misfit"]["bound"] == 10.0


def _fitted_with(path: str, **material):
    d = derived(load_scene({"material": {"dma": path, **material}, "asperities": {"count": 1},
                            "sliding": {"load": 0.04, "velocity": 0.5}, "mesh": {"cells": 8},
                            "output": {"want": ["contact"]}}))
    return d["relaxation"], d["dma_fit"]


def test_the_bound_only_with_dma():
    with pytest.raises(SceneError, match="material.dma_max_misfit = 0.1: only with material.dma"):
        load_scene({"material": {"E_long": 2.94, "dma_max_misfit": 0.1}})
    with pytest.raises(SceneError, match="dma_max_misfit"):
        load_scene({"material": {"dma": "x.csv", "dma_max_misfit": 0.0}})


def test_summary_reports_the_misfit(tmp_path, capsys):
    f, s, lo = _curve()
    path = _write(tmp_path / "c.csv", f, s, lo)
    assert cli.main(["run", _scene_file(tmp_path, path), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    fit = json.loads((tmp_path / "o" / "summary.json").read_text())["derived"]["dma_fit"]
    assert set(fit["misfit"]) == {"storage_max_rel_error", "loss_max_rel_error", "max_rel_error", "bound"}
    # an exact five-term curve on the fit's fixed two-per-decade grid: measured 1.45 % (the grid's ripple
    # and the window ends), well inside the default bound
    assert 0.0 < fit["misfit"]["max_rel_error"] < 0.02


def test_a_missing_column_names_the_header_the_file_needs(tmp_path):
    path = tmp_path / "no_loss.csv"
    path.write_text("frequency [Hz],E_storage\n" + "\n".join(f"{f},{3.0 + f}" for f in range(1, 7)) + "\n")
    with pytest.raises(SceneError) as info:
        load_scene({"material": {"dma": str(path)}})
    assert ("required: 'frequency [Hz]' or 'frequency [rad/s]', 'E_storage', 'E_loss'") in str(info.value)


def test_a_misfit_equal_to_the_bound_is_accepted_and_one_just_above_it_refused(tmp_path):
    """The bound is inclusive: the same curve (the fit is deterministic, so its misfit repeats exactly)
    passes with ``dma_max_misfit`` set to its misfit and is refused with the next smaller float."""
    f, s, lo = _curve()
    rng = np.random.default_rng(5)
    path = _write(tmp_path / "m.csv", f, s * (1 + 0.01 * rng.standard_normal(len(f))), lo)
    _, fit = _fitted_with(path, dma_max_misfit=1.0)
    worst = fit["misfit"]["max_rel_error"]
    _, again = _fitted_with(path, dma_max_misfit=worst)
    assert again["misfit"]["max_rel_error"] == worst and again["misfit"]["bound"] == worst
    below = float(np.nextafter(worst, 0.0))
    with pytest.raises(SceneError, match=r"m\.csv'?: the fitted Prony series misses the data by .* above "
                                         rf"material\.dma_max_misfit = {below:g}"):
        _fitted_with(path, dma_max_misfit=below)


#: E_inf = 1 and 14 terms E = 10^k at tau = 10^-k: E(0)/E_inf = 1.1e13, beyond the creep form's 1e12
STIFF = RelaxationSeries(1.0, tuple(RelaxationTerm(10.0**k, 10.0**-k) for k in range(14)))


def test_a_series_without_a_stable_creep_form_is_refused_naming_its_source(tmp_path):
    f = np.logspace(-4, 16, 81)  # the whole transition, plateau to plateau
    e = STIFF.complex_modulus(2 * np.pi * f)
    path = _write(tmp_path / "stiff.csv", f, e.real, e.imag)
    with pytest.raises(SceneError) as info:
        _fitted_with(path, dma_max_misfit=1.0)
    assert str(info.value).startswith(f"material.dma = {path}: no stable creep form: E(0)/E_inf = ")
    assert "allowed: E(0)/E_inf <= 1e+12" in str(info.value)
    inline = {"E_inf": 1.0, "terms": [{"E": t.E, "tau": t.tau} for t in STIFF.terms]}
    with pytest.raises(SceneError) as info:
        derived(load_scene({"material": {"relaxation": inline}}))
    assert str(info.value).startswith("material.relaxation = (the series): no stable creep form: ")
