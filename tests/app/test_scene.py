"""Scene validation (docs/scene-format.md): defaults, every kind of bad input, overrides, derived figures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bem.material.viscoelastic import Material
from elastowear import catalog as presets
from elastowear.scene import (
    Scene,
    SceneError,
    apply_overrides,
    derived,
    load_scene,
    parse_override,
    planned_cells,
)
from elastowear.scene.base import CELL_BUDGET

FIG2 = presets.raw("fig2")


def error_of(data: dict, overrides: tuple[str, ...] = ()) -> str:
    with pytest.raises(SceneError) as info:
        load_scene(data, overrides)
    return str(info.value)


def test_defaults_filled_in():
    s = load_scene({})
    assert s.material.nu == 0.47 and s.material.E == 1.0 and s.material.E_long is None
    assert s.material.terms() == ()
    assert (s.asperities.radius, s.asperities.count, s.asperities.spacing) == (1.0, 3, 1.0)
    assert (s.sliding.load, s.sliding.velocity) == (0.12, 1.25)
    assert s.mesh.cells == 48
    assert (s.stress.depth, s.stress.points) == (None, None)
    w = s.wear
    assert (w.g, w.m, w.cycle_time, w.window, w.initial_damage, w.path) == (1.0, 0.3, 1.0, "auto", 0.0, 10.0)
    assert (w.threshold, w.resolution, w.window_used()) == (0.0, 40, 2.0)
    assert s.output.want == ["contact", "stress_profile", "stress_xz", "wear", "vtk", "plots"]
    np.testing.assert_allclose(s.asperities.centres(), [[-1, 0], [0, 0], [1, 0]], rtol=1e-12)


# -- one test per kind of invalid input: the message names key, value and what is allowed -------------------
def test_unknown_key():
    msg = error_of({"material": {"nu": 0.4, "poisson": 0.3}})
    assert "material.poisson" in msg and "0.3" in msg and "unknown key" in msg and "E_long" in msg


def test_unknown_section():
    msg = error_of({"solver": {"tol": 1e-9}})
    assert "solver" in msg and "unknown key" in msg and "material" in msg


def test_wrong_type():
    msg = error_of({"material": {"nu": "0.3"}})
    assert "material.nu" in msg and "'0.3'" in msg and "0 <= nu < 0.5" in msg
    msg = error_of({"asperities": {"count": 2.5}})
    assert "asperities.count" in msg and "2.5" in msg and "integer" in msg
    msg = error_of({"material": 3})
    assert "material = 3" in msg and "table" in msg


@pytest.mark.parametrize(
    ("data", "key", "value", "allowed"),
    [
        ({"material": {"nu": 0.5}}, "material.nu", "0.5", "0 <= nu < 0.5"),
        ({"material": {"nu": -0.1}}, "material.nu", "-0.1", "0 <= nu < 0.5"),
        ({"material": {"E": 0.0}}, "material.E", "0.0", "E > 0"),
        ({"material": {"c": 0.5, "lambdas": [1.0]}}, "material.c", "0.5", "c >= 1"),
        ({"material": {"creep": [{"k": -1.0, "lambda": 1.0}]}}, "material.creep[0].k", "-1.0", "k >= 0"),
        ({"material": {"c": 2.0, "lambdas": [1.0, 0.0]}}, "material.lambdas[1]", "0.0", "each > 0"),
        ({"asperities": {"radius": -1.0}}, "asperities.radius", "-1.0", "radius > 0"),
        ({"asperities": {"count": 0}}, "asperities.count", "0", "integer >= 1"),
        ({"sliding": {"load": 0.0}}, "sliding.load", "0.0", "load > 0"),
        ({"sliding": {"velocity": -1.0}}, "sliding.velocity", "-1.0", "velocity >= 0"),
        ({"mesh": {"cells": 3}}, "mesh.cells", "3", "[4, 1024]"),
        ({"mesh": {"cells": 2000}}, "mesh.cells", "2000", "[4, 1024]"),
        ({"stress": {"depth": 0.0}}, "stress.depth", "0.0", "depth > 0"),
        ({"stress": {"points": 1}}, "stress.points", "1", "[2, 10000]"),
        ({"wear": {"g": 0.0}}, "wear.g", "0.0", "g > 0"),
        ({"wear": {"m": 25.0}}, "wear.m", "25.0", "0 < m <= 20"),
        ({"wear": {"cycle_time": 0.0}}, "wear.cycle_time", "0.0", "cycle_time > 0"),
        ({"wear": {"window": -2.0}}, "wear.window", "-2.0", "window > 0"),
        ({"wear": {"initial_damage": 1.0}}, "wear.initial_damage", "1.0", "0 <= initial_damage < 1"),
        ({"wear": {"path": 0.0}}, "wear.path", "0.0", "path > 0"),
        ({"output": {"want": ["contact", "movie"]}}, "output.want[1]", "'movie'", "stress_profile"),
        ({"sliding": {"load": math.nan}}, "sliding.load", "nan", "load > 0"),
    ],
)
def test_out_of_range(data, key, value, allowed):
    msg = error_of(data)
    assert f"{key} = {value}" in msg and allowed in msg


@pytest.mark.parametrize(
    ("data", "keys"),
    [
        ({"material": {"E": 1.0, "E_long": 0.5}}, ("material.E", "material.E_long")),
        ({"material": {"creep": [{"k": 1.0, "lambda": 1.0}], "c": 5.0, "lambdas": [1.0]}},
         ("material.creep", "material.c")),
        ({"asperities": {"positions": [[0.0, 0.0]], "count": 1}},
         ("asperities.positions", "asperities.count")),
    ],
)
def test_exclusive_keys_both_given(data, keys):
    msg = error_of(data)
    assert all(k in msg for k in keys) and ("either" in msg or "exactly one" in msg)


def test_shorthand_incomplete():
    assert "material.c" in error_of({"material": {"lambdas": [1.0]}})
    assert "material.lambdas" in error_of({"material": {"c": 5.0}})


def test_close_and_merging_asperities_are_accepted():
    """No a-priori overlap rule: contacts that approach or merge are solved as one contact."""
    assert load_scene({"asperities": {"count": 3, "spacing": 0.5}}).asperities.n == 3
    load_scene({"asperities": {"positions": [[0.0, 0.0], [3.0, 0.0], [0.0, 0.2]]}})


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({"asperities": {"count": 3, "radii": [1.0, 2.0]}},
         ("asperities.radii", "3 (asperities.count), 2 given")),
        ({"asperities": {"positions": [[0.0, 0.0], [2.0, 0.0]], "heights": [0.0]}},
         ("asperities.heights", "2 (len(asperities.positions)), 1 given")),
        ({"asperities": {"radius": 1.0, "radii": [1.0, 1.0, 1.0]}},
         ("asperities.radii", "asperities.radius")),
        ({"asperities": {"radii": [1.0, -1.0, 1.0]}}, ("asperities.radii[1]", "greater than 0")),
        ({"asperities": {"random": {"count": 5, "side": 5.0}, "heights": [0.0] * 5}},
         ("asperities.random", "asperities.heights", "excludes")),
        ({"asperities": {"random": {"count": 500, "side": 5.0, "min_distance": 1.0}}},
         ("asperities.random.count = 500", "jams", "count <=")),
        ({"asperities": {"random": {"count": 5, "side": -1.0}}}, ("asperities.random.side", "side > 0")),
        ({"asperities": {"random": {"side": 5.0}}}, ("asperities.random.count", "required")),
    ],
)
def test_asperity_lists_and_fields_validated(data, words):
    msg = error_of(data)
    assert all(w in msg for w in words), msg


def test_random_field_resolved_and_repeatable():
    spec = {"asperities": {"random": {"count": 30, "side": 8.0, "min_distance": 1.0, "height_std": 0.01,
                                      "radius_std": 0.1, "seed": 3}}, "sliding": {"load": 0.5}}
    a, b = load_scene(spec).asperities, load_scene(spec).asperities
    assert np.array_equal(a.centres(), b.centres()) and np.array_equal(a.heights_array(), b.heights_array())
    c = a.centres()
    d = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1]) + 10 * np.eye(len(c))
    assert d.min() >= 1.0 and np.abs(c).max() <= 4.0 and np.all(a.radii_array() > 0)
    other = load_scene(spec, ["asperities.random.seed=4"]).asperities
    assert not np.array_equal(other.centres(), a.centres())
    # the resolved scene reruns exactly, without the generator
    resolved = load_scene(spec).to_dict(resolved=True)
    assert "random" not in resolved["asperities"]
    again = load_scene(resolved).asperities
    assert np.array_equal(again.centres(), c) and np.array_equal(again.radii_array(), a.radii_array())


def test_load_that_does_not_fit_the_mesh():
    msg = error_of({"asperities": {"count": 3}, "mesh": {"cells": 1024}})
    assert "mesh.cells = 1024" in msg and f"{CELL_BUDGET:.0e}" in msg and "mesh.cells <=" in msg
    allowed = int(msg.rsplit("mesh.cells <=", 1)[1].split()[0])
    assert planned_cells(load_scene({"mesh": {"cells": int(0.97 * allowed)}})) <= CELL_BUDGET


def test_load_too_large_for_the_asperity():
    msg = error_of({"asperities": {"count": 1}, "sliding": {"load": 50.0}})
    assert "sliding.load = 50.0" in msg and "contact radius below the sphere radius" in msg


def test_several_errors_reported_together():
    msg = error_of({"material": {"nu": 0.9}, "wear": {"m": 0.0}})
    assert "material.nu" in msg and "wear.m" in msg and len(msg.splitlines()) == 2


def test_no_raw_pydantic_dump():
    msg = error_of({"material": {"nu": "x"}})
    assert "pydantic" not in msg and "errors.pydantic.dev" not in msg and "validation error" not in msg


# -- overrides -----------------------------------------------------------------------------------------
def test_set_parses_toml_literals_and_falls_back_to_string():
    assert parse_override("material.nu=0.3") == (["material", "nu"], 0.3)
    assert parse_override("asperities.count = 5") == (["asperities", "count"], 5)
    assert parse_override("output.want=['contact']") == (["output", "want"], ["contact"])
    assert parse_override("wear.window=inf")[1] == math.inf
    assert parse_override("title=hello world") == (["title"], "hello world")
    with pytest.raises(SceneError, match="section.key=value"):
        parse_override("material.nu")
    with pytest.raises(SceneError, match="section.key=value"):
        parse_override("material..nu=1")


def test_set_applies_and_validates():
    s = load_scene(FIG2, ["sliding.velocity=3.5", "title=my case", "wear.window=inf"])
    assert s.sliding.velocity == 3.5 and s.title == "my case" and math.isinf(s.wear.window)
    assert "sliding.velocity = -1" in error_of(FIG2, ("sliding.velocity=-1",))
    assert "asperities.count = 'three'" in error_of(FIG2, ("asperities.count=three",))
    with pytest.raises(SceneError, match="is not a table"):
        load_scene(FIG2, ["title.x=1"])


def test_set_replaces_exclusive_partners_from_the_file():
    s = load_scene(FIG2, ["material.E=5.0"])
    assert s.material.E == 5.0 and s.material.E_long is None
    s = load_scene(FIG2, ["material.creep=[{k = 1.0, lambda = 0.5}]"])
    assert s.material.c is None and s.material.terms()[0].lam == 0.5
    s = load_scene(FIG2, ["asperities.positions=[[0.0, 0.0], [2.0, 1.0]]"])
    assert s.asperities.count is None and s.asperities.n == 2
    # Both sides given in overrides is still an error.
    assert "exactly one" in error_of(FIG2, ("material.E=5.0", "material.E_long=1.0"))
    assert apply_overrides(FIG2, []) == FIG2


def test_window_inf_round_trips_through_json_form():
    s = load_scene({"wear": {"window": math.inf}})
    d = s.to_dict(json_safe=True)
    assert d["wear"]["window"] == "inf"
    assert load_scene(d) == s
    assert "wear.window = 'forever'" in error_of({"wear": {"window": "forever"}})


def test_resolved_scene_round_trips():
    for name in ("fig2", "single", "single_viscoelastic"):
        s = presets.load(name)
        assert load_scene(s.to_dict()) == s


# -- material and derived quantities ---------------------------------------------------------------------
def test_material_shorthand_and_long_term_modulus():
    s = load_scene(FIG2)
    m = s.material.build()
    assert isinstance(m, Material)
    assert m.c_eff == pytest.approx(5.0, rel=1e-12) and m.E_long == pytest.approx(2.94, rel=1e-12)
    assert m.G_long == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(m.k, [4.0 / (3 * lam) for lam in (0.001, 0.005, 0.0002)], rtol=1e-12)
    explicit = load_scene({"material": {"E": 5 * 2.94, "nu": 0.47, "creep": [
        {"k": 4.0 / (3 * lam), "lambda": lam} for lam in (0.001, 0.005, 0.0002)]}}).material.build()
    assert explicit.E == pytest.approx(m.E, rel=1e-12) and np.allclose(explicit.k, m.k, rtol=1e-12, atol=0)


def test_derived_single_sphere_matches_physics_notes():
    s = load_scene({"material": {"nu": 0.47, "E_long": 2.94}, "asperities": {"count": 1},
                    "sliding": {"load": 0.12, "velocity": 1.0}})
    d = derived(s)
    assert d["P_prime"] == pytest.approx(0.12, rel=1e-12) and d["V_prime"] == pytest.approx(1.0, rel=1e-12)
    # 4-digit values: their rounding reaches 5e-5 (measured 7.7e-6)
    assert d["hertz_long"]["a"] == pytest.approx(0.2878, abs=1e-4)
    assert d["hertz_long"]["p0"] == pytest.approx(0.6915, abs=1e-4)
    assert d["hertz_long"]["approach"] == pytest.approx(0.0829, abs=1e-4)
    assert d["hertz_instantaneous"] == d["hertz_long"] and d["deborah"] == [] and d["c_eff"] == 1.0


def test_derived_fig2():
    d = derived(load_scene(FIG2))
    assert d["c_eff"] == pytest.approx(5.0, rel=1e-12) and d["E"] == pytest.approx(14.7, rel=1e-12)
    assert d["G_long"] == pytest.approx(1.0, rel=1e-12) and d["P_prime"] == pytest.approx(0.12, rel=1e-12)
    a = d["hertz_long"]["a"]
    assert a == pytest.approx(0.2878 / 3 ** (1 / 3), rel=5e-4)  # P/3; 0.2878: 4 digits
    np.testing.assert_allclose(d["deborah"], [1.25 * lam / a for lam in (0.001, 0.005, 0.0002)], rtol=1e-12)
    assert d["hertz_instantaneous"]["a"] == pytest.approx(a / 5 ** (1 / 3), rel=1e-12)
    assert d["n_asperities"] == 3 and d["spacing_ratio"] == 1.0


def test_spacing_ratio():
    assert load_scene({"asperities": {"count": 1}}).asperities.spacing_ratio() == 1.0
    row = load_scene({"asperities": {"radius": 2.0, "count": 2, "spacing": 3.0}})
    assert row.asperities.spacing_ratio() == 1.5
    pos = load_scene({"asperities": {"positions": [[2.0, 0.0], [0.0, 0.0], [4.0, 0.0]]}})
    assert pos.asperities.spacing_ratio() == 2.0


def test_all_presets_validate():
    names = presets.names()
    assert presets.DEFAULT == "fig2" and names[0] == "fig2"
    for required in ("single", "single_viscoelastic", "fig3_v0.5", "fig3_v0.5_de", "fig4_c20", "fig4_c20_de",
                     "fig5_v3", "fig6_v10_c50_de"):
        assert required in names
    for name in names:
        s = presets.load(name)
        assert isinstance(s, Scene) and s.title
    de = derived(presets.load("fig3_v1.25_de"))["deborah"]
    lit = derived(presets.load("fig3_v1.25"))["deborah"]
    np.testing.assert_allclose(de, 300 * np.asarray(lit), rtol=1e-12)
    assert max(derived(presets.load("fig6_v10_c5"))["deborah"]) <= 0.26  # physics.md §4: literal De <= 0.25
    assert derived(presets.load("single_viscoelastic"))["deborah"][0] == pytest.approx(1.0, abs=0.01)
    assert presets.load("single").material.build().is_elastic


def test_unknown_preset():
    with pytest.raises(SceneError, match="fig2"):
        presets.load("fig9")


# -- property test -----------------------------------------------------------------------------------------
RANGES = {
    # key: (strategy of valid values, an invalid value)
    ("material", "nu"): (st.floats(0.0, 0.4999), 0.5),
    ("material", "E"): (st.floats(0.5, 1e6), -1.0),
    ("sliding", "load"): (st.floats(1e-4, 0.5), 0.0),
    ("sliding", "velocity"): (st.floats(0.0, 1e4), -1e-3),
    ("mesh", "cells"): (st.integers(4, 200), 1025),
    ("wear", "m"): (st.floats(1e-3, 20.0), 20.5),
    ("wear", "initial_damage"): (st.floats(0.0, 0.999), 1.0),
    ("wear", "window"): (st.one_of(st.floats(1e-3, 1e3), st.just(math.inf)), 0.0),
    ("stress", "points"): (st.integers(2, 10000), 10001),
}


@settings(max_examples=60, deadline=None)
@given(st.fixed_dictionaries({k: v[0] for k, v in RANGES.items()}), st.sampled_from(sorted(RANGES)))
def test_property_valid_accepted_invalid_rejected(values, bad_key):
    # contact only: the stress stages' resource limits (scene.check_resources) are tested on their own
    data: dict = {"asperities": {"count": 3, "spacing": 10.0}, "output": {"want": ["contact"]}}
    for (section, key), v in values.items():
        data.setdefault(section, {})[key] = v
    s = load_scene(data)
    assert getattr(getattr(s, bad_key[0]), bad_key[1]) == values[bad_key]
    data[bad_key[0]][bad_key[1]] = RANGES[bad_key][1]
    with pytest.raises(SceneError) as info:
        load_scene(data)
    assert f"{bad_key[0]}.{bad_key[1]} = " in str(info.value)
