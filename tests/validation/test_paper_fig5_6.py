"""The report item ``paper_fig5_6`` (the full report's; run here with the quick mode's grids): its figure,
trend table and check, and the threshold law's presets reaching the wear kinetics."""

from __future__ import annotations

import pytest

from elastowear import catalog
from validation import cases, figures


def test_fig5_6_trends_and_the_threshold_presets(tmp_path):
    """Each variant's rows of the trend table; the threshold presets' incubation path against their
    preset without threshold: S'*_th / S'* = (max sigma~ / (max sigma~ - sigma~_th))^m, the incubation at
    the profile's maximum with the same L' and Q0 (physics.md section 6; to rounding, measured 2e-16)."""
    mode = cases.Mode(True)
    (fig,) = figures.fig5_6(mode, tmp_path)
    assert fig.key == "paper_fig5_6" and fig.title == "Figs. 5-6: wear curves by velocity and by c"
    assert (tmp_path / fig.png).stat().st_size > 1000
    assert [c.name for c in fig.checks] == [
        "literal: velocity effect on the incubation path (spread over V' = 0.5..3)"]
    assert all(c.passed for c in fig.checks)
    for label in figures.WEAR_VARIANTS:
        for trend in ("higher V gives a shorter incubation (Fig. 5)",
                      "lower V gives a thicker first layer (Fig. 5)",
                      "c = 1 has the longest incubation and lowest steady rate (V' = 3)",
                      "c = 1 has the longest incubation and lowest steady rate (V' = 10)"):
            assert f"| {label} | {trend} |" in fig.text
    names = figures.FIG5 + tuple(n for ns in figures.FIG6.values() for n in ns)
    for n in names:
        for v in ("", "_de"):
            # the cases fig5_6 solved (solve_case is cached: the same arguments return them)
            plain = figures.solve_case(figures._name(n, v), mode.figure_cells, 40, True, True)
            th = figures.solve_case(figures._name(n, v + "_th"), mode.figure_cells, 40, True, True)
            wear = catalog.load(figures._name(n, v + "_th")).wear
            assert wear.threshold > 0
            smax = float(plain.sigma.max())
            expect = (smax / (smax - wear.threshold)) ** wear.m
            assert th.wear.incubation_path / plain.wear.incubation_path == pytest.approx(expect, rel=1e-12)
