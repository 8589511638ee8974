"""Signals that land where an exception cannot unwind cleanly: between the creation of a run's partial
directory and the cleanup that guards it, and inside code that turns the signal's exception into another
error (a C extension's initialisation). Either way nothing is left and the exit status is the signal's."""

from __future__ import annotations

import os
import signal
import tempfile

import pytest

import elastowear.cli as cli
from elastowear.output import files


@pytest.fixture
def on_term():
    previous = signal.signal(signal.SIGTERM, cli._on_signal)
    yield
    signal.signal(signal.SIGTERM, previous)


def test_a_signal_right_after_the_partial_directory_is_made_leaves_nothing(tmp_path, monkeypatch, on_term):
    made, real = [], tempfile.mkdtemp

    def mkdtemp(*args, **kwargs):
        path = real(*args, **kwargs)
        made.append(path)
        os.kill(os.getpid(), signal.SIGTERM)  # before mkdtemp has returned the path to its caller
        return path

    monkeypatch.setattr(files.tempfile, "mkdtemp", mkdtemp)
    with pytest.raises(cli.Terminated):
        with files.RunDirectory(tmp_path / "out"):
            pytest.fail("the signal ends the run before its body")
    assert made and os.listdir(tmp_path) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["TERM", "INT"])
def test_an_error_that_a_signal_caused_is_reported_as_the_signal(capsys, monkeypatch, sig):
    def command(name, argv):
        try:
            os.kill(os.getpid(), sig)
        except BaseException:  # what an interrupted extension-module initialisation reports instead
            raise ImportError("initialization failed") from None
        return 0

    monkeypatch.setattr(cli, "_dispatch", command)
    assert cli.main(["summits"]) == 128 + sig
    err = capsys.readouterr().err
    assert f"terminated by {signal.Signals(sig).name}" in err and "internal error" not in err
    monkeypatch.setattr(cli, "_dispatch", lambda name, argv: (_ for _ in ()).throw(ImportError("no")))
    assert cli.main(["summits"]) == 1  # without a signal the same error is an internal one
    assert "internal error: ImportError: no" in capsys.readouterr().err


def test_a_signal_raised_inside_mkdtemp_after_its_mkdir_leaves_nothing(tmp_path, monkeypatch):
    # with other threads in the process the blocked signal is taken by one of them and raised in the main
    # thread at once, possibly between mkdtemp's mkdir and its return: the path never reaches the caller
    real = tempfile.mkdtemp
    (tmp_path / ".out.partial-other").mkdir()  # another run's partial directory stays

    def mkdtemp(*args, **kwargs):
        real(*args, **kwargs)
        raise cli.Terminated(signal.SIGTERM)

    monkeypatch.setattr(files.tempfile, "mkdtemp", mkdtemp)
    with pytest.raises(cli.Terminated):
        with files.RunDirectory(tmp_path / "out"):
            pytest.fail("the signal ends the run before its body")
    assert os.listdir(tmp_path) == [".out.partial-other"]
