"""Hostile inputs found by fuzzing: each is refused with exit status 2 and one stderr line naming the key
(or runs), before any work, leaving nothing on disk; never a traceback, a hang or a late failure.

Cheap scenes throughout (small ``mesh.cells``, few stages), in-process ``cli.main`` calls; subprocesses
only for signals.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import bem.solver.contact
from elastowear import cli
from elastowear.scene import SceneError, check_input_file, load_scene
from elastowear.scene.dma import MasterCurveError, read_master_curve, write_master_curve
from elastowear.scene.input_files import MAX_DMA_BYTES, MAX_SCENE_BYTES

CHEAP = ["--set", 'output.want=["contact"]', "--set", "mesh.cells=8"]


def run_main(capsys, *argv: str) -> tuple[int, str, str]:
    rc = cli.main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def one_line(err: str) -> str:
    """The single stderr line of a failure (asserting there is exactly one and no traceback)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("elastowear: "), err
    return lines[0]


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if the contact solver is reached (the check must come before any work)."""
    def solve(*args, **kwargs):
        raise AssertionError("the contact solver ran: the check did not come before the work")

    monkeypatch.setattr(bem.solver.contact, "solve_contact", solve)


def dma_scene(tmp_path: Path, dma: str) -> str:
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps({"material": {"dma": dma}, "asperities": {"count": 1},
                                   "sliding": {"load": 0.04, "velocity": 0.5}, "mesh": {"cells": 8},
                                   "output": {"want": ["contact"]}}))
    return str(path)


# -- 1. input files: regular, bounded, never opened otherwise ---------------------------------------------
@pytest.mark.parametrize("kind", ["fifo", "device", "directory"])
def test_scene_that_is_not_a_regular_file_exits_2_at_once(tmp_path, capsys, no_work, kind):
    path = {"fifo": tmp_path / "scene.toml", "device": Path("/dev/zero"), "directory": tmp_path}[kind]
    if kind == "fifo":
        os.mkfifo(path)  # opening it would block until a writer appears
    t0 = time.perf_counter()
    rc, _, err = run_main(capsys, "run", str(path), "--out", str(tmp_path / "out"))
    line = one_line(err)
    what = {"fifo": "is a FIFO", "device": "is a character device", "directory": "is a directory"}[kind]
    assert rc == 2 and "scene file" in line and str(path) in line and what in line, line
    assert time.perf_counter() - t0 < 5.0
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_dma_file_that_is_not_a_regular_file_exits_2_at_once(tmp_path, capsys, no_work, kind):
    path = tmp_path / "curve.csv" if kind == "fifo" else Path("/dev/zero")
    if kind == "fifo":
        os.mkfifo(path)
    t0 = time.perf_counter()
    rc, _, err = run_main(capsys, "run", dma_scene(tmp_path, str(path)), "--out", str(tmp_path / "out"))
    line = one_line(err)
    assert rc == 2 and "material.dma" in line and str(path) in line and "allowed: a regular file" in line
    assert time.perf_counter() - t0 < 5.0
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("key", "limit"), [("scene file", MAX_SCENE_BYTES), ("DMA file", MAX_DMA_BYTES)])
def test_oversized_input_is_refused_before_reading(tmp_path, key, limit):
    big = tmp_path / "big"
    with open(big, "wb") as fh:  # sparse: the size is there, the bytes are not written
        fh.truncate(limit + 1)
    with pytest.raises(SceneError, match=f"^{key} '.*big': {limit + 1} bytes, more than {limit} bytes"):
        check_input_file(big, key, limit)
    assert check_input_file(big, key, limit + 1) == big  # the limit itself is allowed
    if key == "scene file":
        with pytest.raises(SceneError, match="^scene file .* more than"):
            load_scene(big)


def test_oversized_dma_is_named_by_its_key(tmp_path, capsys, no_work):
    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:
        fh.truncate(MAX_DMA_BYTES + 1)
    rc, _, err = run_main(capsys, "run", dma_scene(tmp_path, str(big)), "--out", str(tmp_path / "out"))
    line = one_line(err)
    assert rc == 2 and "material.dma" in line and f"more than {MAX_DMA_BYTES} bytes" in line


def test_dma_row_with_more_values_than_the_header_names_file_and_line(tmp_path):
    path = tmp_path / "four.csv"
    f = np.logspace(-2, 2, 6)
    write_master_curve(path, f, 1.0 + f, 0.5 * f)
    lines = path.read_text().splitlines()
    lines[3] += ",7.0"  # the third data row, line 4 of the file
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(MasterCurveError, match=r"four\.csv'.*line 4: 4 columns, the header \(line 1\) has 3"):
        read_master_curve(path)
