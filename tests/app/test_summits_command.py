"""``elastowear summits``: a height map of three paraboloid caps (radius 1) becomes a scene of three
asperities at the caps' relative positions with their radius; --out and its refusals."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from elastowear.summits import main

CAPS = ((0.16, 0.16, 0.0), (0.48, 0.2, -0.002), (0.3, 0.47, -0.001))  # centre x, y and apex height


@pytest.fixture()
def scan(tmp_path):
    n, dx = 64, 0.01
    x = (np.arange(n) + 0.5) * dx
    X, Y = np.meshgrid(x, x, indexing="ij")
    h = np.full((n, n), -1.0)
    for cx, cy, top in CAPS:
        h = np.maximum(h, top - ((X - cx) ** 2 + (Y - cy) ** 2) / 2.0)
    path = tmp_path / "map.npy"
    np.save(path, h)
    return path


def test_summits_of_three_caps(scan, tmp_path, capsys):
    args = [str(scan), "--pixel-size", "0.01", "--length-unit", "m"]
    assert main(args) == 0
    scene = tomllib.loads(capsys.readouterr().out)
    assert "surface" not in scene and set(scene["asperities"]) == {"positions", "radii", "heights"}
    pos = np.array(scene["asperities"]["positions"])
    placed = np.array([c[:2] for c in CAPS])
    # the caps sit on pixel centres: relative positions exact to rounding (1e-12), in any order
    order = [int(np.argmin(np.abs(pos - p - (pos[0] - placed[0])).sum(axis=1))) for p in placed]
    assert sorted(order) == [0, 1, 2]
    assert np.abs((pos[order] - pos[order][0]) - (placed - placed[0])).max() < 1e-12
    # paraboloids of radius 1: the mean curvature at the summit gives the radius (to rounding, 1e-12)
    assert scene["asperities"]["radii"] == pytest.approx([1.0, 1.0, 1.0], rel=1e-12)
    assert len(scene["asperities"]["heights"]) == 3
    out = tmp_path / "scene.toml"
    assert main([*args, "--out", str(out)]) == 0
    written = tomllib.loads(out.read_text())["asperities"]
    assert np.array(written["positions"]) == pytest.approx(pos, abs=1e-15)
    assert written["radii"] == pytest.approx(scene["asperities"]["radii"], abs=1e-15)
    assert main([*args, "--out", str(out)]) == 2  # exists, no --force
    assert "exists" in capsys.readouterr().err
    assert main([*args, "--out", str(out), "--force"]) == 0


def test_a_scene_without_surface_is_refused(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("[material]\nnu = 0.3\n")
    assert main([str(path)]) == 2
    assert "the scene has no [surface]" in capsys.readouterr().err
