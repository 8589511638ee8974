"""Rainflow damage of a load history: one asperity (a single-peak history) reduces exactly to the paper's
one-cycle law; the ASTM E1049 example counts; a periodic history is invariant under rotation."""

import numpy as np
import pytest

from wear.cycles import depth_damage, history_damage, rainflow_cycles

G, DT, M = 2.0, 0.5, 0.3


def test_single_peak_is_the_one_cycle_law_exactly():
    x = np.linspace(-8.0, 8.0, 801)
    sigma = 0.083 / (1.0 + (x - 0.37) ** 2) + 0.01 / (1.0 + x**2) ** 2  # one maximum, never zero
    assert history_damage(sigma, G, DT, M, periodic=False) == G * DT * sigma.max() ** M
    th = 0.02
    assert history_damage(sigma, G, DT, M, periodic=False, threshold=th) == pytest.approx(
        G * DT * (sigma.max() - th) ** M, rel=1e-15)


def test_astm_e1049_example():
    # ASTM E1049-85 (2017) Fig. 6 as a plain series: ranges 3 (1/2), 4 (3/2), 6 (1/2), 8 (1), 9 (1/2);
    # as an isolated surface's history the ends are 0 (closed_history), which adds the ranges to 0
    series = np.array([-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0])
    ranges, counts = rainflow_cycles(series[1:-1], periodic=False)  # 0, 1, -3, ..., 4, 0
    got: dict[float, float] = {}
    for r, c in zip(ranges, counts, strict=True):
        got[float(r)] = got.get(float(r), 0.0) + float(c)
    # by hand (ASTM rules on 0, 1, -3, 5, -1, 3, -4, 4, 0): the pair (-1, 3) is a full cycle of 4; residue
    # 0, 1, -3, 5, -4, 4, 0 gives half cycles 1, 4, 8, 9, 8, 4
    assert got == {4.0: 1.0 + 0.5 + 0.5, 1.0: 0.5, 8.0: 1.0, 9.0: 0.5}
    want = 1.0 * (2.0 * 4.0**M + 0.5 * 1.0**M + 1.0 * 8.0**M + 0.5 * 9.0**M)
    assert history_damage(series[1:-1], 1.0, 1.0, M, periodic=False) == pytest.approx(want, rel=1e-15)


def test_two_peaks_count_the_dip():
    # 0 -> 1 -> 0.4 -> 1 -> 0: a full cycle of range 0.6 and two half cycles of range 1
    sigma = np.array([1.0, 0.4, 1.0])
    assert history_damage(sigma, G, DT, M, periodic=False) == pytest.approx(G * DT * (1.0 + 0.6**M),
                                                                                    rel=1e-12)


def test_periodic_history_is_rotation_invariant_and_full_cycles():
    rng = np.random.default_rng(1)
    s = 0.05 + 0.1 * rng.random(64)
    base = history_damage(s, G, DT, M, periodic=True)
    for k in (1, 17, 40):
        assert history_damage(np.roll(s, k), G, DT, M, periodic=True) == pytest.approx(base, rel=1e-13)
    ranges, counts = rainflow_cycles(s, periodic=True)
    # started and closed at the maximum: the residue's half cycles pair up into full cycles
    for r in np.unique(ranges):
        assert counts[ranges == r].sum() % 1.0 == 0.0
    # one bump per period: one cycle from the minimum to the maximum
    bump = 0.05 + np.exp(-np.linspace(-3, 3, 50) ** 2)
    assert history_damage(bump, G, DT, M, periodic=True) == pytest.approx(
        G * DT * (bump.max() - bump.min()) ** M, rel=1e-14)


def test_depth_damage_and_bad_input():
    x = np.linspace(-4, 4, 101)
    hist = np.stack([a / (1 + x**2) for a in (0.1, 0.2, 0.05)], axis=1)
    want = [G * DT * float(v) ** M for v in hist.max(axis=0)]
    np.testing.assert_array_equal(depth_damage(hist, G, DT, M, False), want)
    with pytest.raises(ValueError, match="m = "):
        history_damage(hist[:, 0], G, DT, -1.0, False)
    with pytest.raises(ValueError, match="history"):
        history_damage(np.array([np.nan, 1.0]), G, DT, M, False)
