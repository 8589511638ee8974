"""Sweeps on a cluster whose workers do not share the client's disk.

Real processes: a ``dask scheduler`` on 127.0.0.1 and ``dask worker`` processes, each in its own working
directory and, where a private mount namespace can be made (``unshare -m``), with a tmpfs mounted over the
parent of the client's ``--out`` so that the workers cannot see it; in every case the workers carry
:data:`elastowear.sweep.guard.CLIENT_OUT_ENV`, so a task that opens a path under the client's output fails.
The command runs as a subprocess (``python -m elastowear sweep``). A preload module of the test's own
(:data:`PRELOAD`) logs each case a worker starts (case id and worker pid), can slow every case down, and
makes one velocity raise, so that faults can be placed mid-case. Every process is started in its own
session and killed by process group in the fixtures' finalisers; every wait is bounded.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from test_sweep import TINY

import elastowear
from bem._runtime import parallel
from elastowear.sweep import cluster as sweep_cluster
from elastowear.sweep import run as sweep_mod
from elastowear.sweep import transfer
from elastowear.sweep.guard import CLIENT_OUT_ENV

#: The worktree whose code the processes run (first on their PYTHONPATH).
ROOT = Path(elastowear.__file__).resolve().parents[1]
#: Seconds any start-up, command or shut-down may take before the test fails.
BOUND = 120.0
#: The velocity whose case raises on the workers (:data:`PRELOAD`).
FAIL_VELOCITY = 9.0
#: A worker preload: log every case's start, optionally slow it, make FAIL_VELOCITY raise.
PRELOAD = '''
import os, time
from pathlib import Path
from elastowear.output.files import NumericalError
from elastowear.sweep import transfer

_real = getattr(transfer, "unwrapped_run_scene", transfer.run_scene)  # Dask may run a preload twice
transfer.unwrapped_run_scene = _real
_log = Path(os.environ["SWEEP_TEST_LOG"])
_slow = float(os.environ.get("SWEEP_TEST_SLOW", "0"))


def run_scene(scene, out_dir, **kw):
    (_log / f"{Path(out_dir).name}.{os.getpid()}.{time.monotonic_ns()}").touch()
    if scene.sliding.velocity == float(os.environ["SWEEP_TEST_FAIL_VELOCITY"]):
        raise NumericalError("contact solver: the active-set iteration did not settle")
    time.sleep(_slow)
    return _real(scene, out_dir, **kw)


transfer.run_scene = run_scene
'''


def _unshare_works() -> bool:
    """Whether this process may make a private mount namespace and mount a tmpfs in it."""
    if shutil.which("unshare") is None or not sys.platform.startswith("linux"):
        return False
    probe = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c",
                            "mount -t tmpfs tmpfs /mnt && umount /mnt"], capture_output=True, timeout=30)
    return probe.returncode == 0


HIDE = _unshare_works()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=BOUND)


class Cluster:
    """A scheduler and worker processes on loopback; the client's output directory ``out`` (its parent
    hidden from the workers when :data:`HIDE`); ``log``: the preload's case-start records."""

    def __init__(self, root: Path, out: Path, slow: float = 0.0, tls: dict[str, str] | None = None) -> None:
        self.root, self.out, self.slow, self.tls = root, out, slow, tls
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self.log = root / "log"
        self.log.mkdir(parents=True, exist_ok=True)
        (root / "preload.py").write_text(PRELOAD)
        self.scheduler_file = root / "scheduler.json"
        self.address = f"{'tls' if tls else 'tcp'}://127.0.0.1:{_free_port()}"
        self.scheduler = self._spawn([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                                      "127.0.0.1", "--port", self.address.rsplit(":", 1)[1], "--no-dashboard",
                                      "--scheduler-file", str(self.scheduler_file), "--idle-timeout", "600",
                                      *self._tls_options()],
                                     root, {"PYTHONPATH": str(ROOT)})  # it unpickles the tasks: our code

    def _tls_options(self) -> list[str]:
        if not self.tls:
            return []
        return ["--tls-ca-file", self.tls["ca"], "--tls-cert", self.tls["cert"], "--tls-key", self.tls["key"]]

    def security(self):
        """The client's TLS settings (None for tcp)."""
        if not self.tls:
            return None
        from distributed.security import Security

        return Security(tls_ca_file=self.tls["ca"], tls_client_cert=self.tls["cert"],
                        tls_client_key=self.tls["key"], require_encryption=True)

    def _spawn(self, cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.Popen:
        proc = subprocess.Popen(cmd, cwd=cwd, env={**os.environ, **(env or {})}, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=(cwd / "stderr.txt").open("ab"))
        self.procs.append(proc)
        return proc

    def start_workers(self, n: int = 2) -> None:
        """``n`` single-threaded workers without a nanny (a killed one stays dead), each in its own
        directory, and wait until the scheduler has them."""
        for _ in range(n):
            wdir = self.root / f"worker{len(self.workers)}"
            (wdir / "tmp").mkdir(parents=True)
            env = {"PYTHONPATH": str(ROOT), CLIENT_OUT_ENV: str(self.out), "TMPDIR": str(wdir / "tmp"),
                   "ELASTOWEAR_THREADS": "1", "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                   "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "SWEEP_TEST_LOG": str(self.log),
                   "SWEEP_TEST_SLOW": str(self.slow), "SWEEP_TEST_FAIL_VELOCITY": str(FAIL_VELOCITY)}
            cmd = [sys.executable, "-m", "distributed.cli.dask_worker", self.address, "--nthreads", "1",
                   "--no-nanny", "--no-dashboard", "--host", "127.0.0.1", "--death-timeout", "60",
                   "--local-directory", str(wdir), "--preload", str(self.root / "preload.py"),
                   *self._tls_options()]
            if HIDE:  # a tmpfs over the output's parent, seen only inside this worker's mount namespace
                cmd = ["unshare", "-m", "--propagation", "private", "sh", "-c",
                       'mount -t tmpfs tmpfs "$0" && exec "$@"', str(self.out.parent), *cmd]
            self.workers.append(self._spawn(cmd, wdir, env))
        self.wait_for_workers(len([w for w in self.workers if w.poll() is None]))

    def wait_for_workers(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout=BOUND, set_as_default=False, security=self.security()) as client:
            client.wait_for_workers(n, timeout=BOUND)

    def run_on_workers(self, fn, *args):
        """``fn(*args)`` on every worker (``Client.run``): worker address -> result."""
        from distributed import Client

        with Client(self.address, timeout=BOUND, set_as_default=False, security=self.security()) as client:
            return client.run(fn, *args)

    def started(self) -> list[tuple[str, int]]:
        """(case id, worker pid) of every case start the preload logged, in order."""
        entries = sorted((p.name.split(".") for p in self.log.iterdir()), key=lambda e: int(e[2]))
        return [(cid, int(pid)) for cid, pid, _ in entries]

    def close(self) -> None:
        for proc in self.procs:
            _kill_group(proc)


@pytest.fixture
def make_cluster(tmp_path) -> Iterator:
    """``make_cluster(name, slow=0.0)``: a new :class:`Cluster` (scheduler only) under ``tmp_path/name``
    whose client output is ``tmp_path/client/out``; all are killed at the end."""
    made: list[Cluster] = []

    def make(name: str, slow: float = 0.0, tls: dict[str, str] | None = None) -> Cluster:
        c = Cluster(tmp_path / name, tmp_path / "client" / "out", slow, tls)
        made.append(c)
        return c

    yield make
    for c in made:
        c.close()


def _sweep_file(tmp_path: Path, velocities: list[float], cs: list[float]) -> Path:
    """A sweep of contact-only 8-cell cases over velocities x c, beside its base scene (under the hidden
    parent of the client's output: only the client reads them)."""
    d = tmp_path / "client"
    d.mkdir(exist_ok=True)
    (d / "tiny.toml").write_text(tomli_w.dumps({**TINY, "output": {"want": ["contact"]}}))
    path = d / "sweep.toml"
    path.write_text(tomli_w.dumps({"title": "cluster", "base": "tiny.toml",
                                   "vary": {"sliding.velocity": velocities, "material.c": cs}}))
    return path


def _command(args: list[str], timeout: float = BOUND, env: dict[str, str] | None = None
             ) -> subprocess.CompletedProcess:
    """``python -m elastowear sweep ARGS`` on this worktree's code, with bounded time."""
    return subprocess.run([sys.executable, "-m", "elastowear", "sweep", *args, "--no-progress"], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})})


def _finished(out: Path) -> dict[str, int]:
    """case id -> mtime (ns) of its summary.json, for every finished case in ``out``."""
    cases = out / "cases"
    return {p.name: (p / "summary.json").stat().st_mtime_ns for p in cases.iterdir()
            if (p / "summary.json").is_file()} if cases.is_dir() else {}


def _data(case_dir: Path) -> dict[str, object]:
    """What a case's files say, without run times: summary.json minus ``timing``, each CSV's bytes, each
    NPZ's arrays (name -> dtype, shape, bytes: the zip member's date is when it was written)."""
    files: dict[str, object] = {}
    for p in sorted(case_dir.iterdir()):
        if p.name == "summary.json":
            summary = json.loads(p.read_text())
            summary.pop("timing")
            files[p.name] = summary
        elif p.suffix == ".npz":
            with np.load(p) as z:
                files[p.name] = {k: (z[k].dtype.str, z[k].shape, z[k].tobytes()) for k in z.files}
        else:
            files[p.name] = p.read_bytes()
    return files


# -- the results reach a client whose output the workers cannot see -------------------------------------
@pytest.mark.slow
def test_every_case_reaches_the_client_equal_to_a_serial_run(tmp_path, make_cluster):
    """Eight cases through ``--scheduler`` on two workers that cannot see ``--out``: every case's files are
    on the client, the data equal to a serial run's bit for bit (both with one kernel thread: the same
    arithmetic), the table byte for byte; no worker saw the output; ``--scheduler-file`` reaches the same
    cluster (nothing left to compute)."""
    sweep = _sweep_file(tmp_path, [1.0, 2.0, 3.0, 4.0], [2.0, 5.0])
    c = make_cluster("cluster")
    c.start_workers(2)
    run = _command([str(sweep), "--out", str(c.out), "--scheduler", c.address])
    assert run.returncode == 0, run.stderr
    assert "8 computed, 0 already finished, 0 failed" in run.stdout and c.address in run.stdout
    assert len(c.started()) == 8 and len({pid for _, pid in c.started()}) == 2  # both workers computed
    if HIDE:  # the workers' view of the output: a tmpfs over its parent, nothing in it
        assert list(c.run_on_workers(os.path.exists, str(c.out)).values()) == [False, False]

    ref = tmp_path / "serial"
    threads = parallel.set_threads(1)
    try:
        assert sweep_mod.main([str(sweep), "--out", str(ref), "--serial", "--no-progress"]) == 0
    finally:
        parallel.set_threads(threads)
    ids = sorted(p.name for p in (ref / "cases").iterdir())
    assert sorted(p.name for p in (c.out / "cases").iterdir()) == ids and len(ids) == 8
    for cid in ids:
        assert _data(c.out / "cases" / cid) == _data(ref / "cases" / cid), cid
    assert (c.out / "sweep.csv").read_bytes() == (ref / "sweep.csv").read_bytes()

    again = _command([str(sweep), "--out", str(c.out), "--scheduler-file", str(c.scheduler_file)])
    assert again.returncode == 0, again.stderr
    assert "0 computed, 8 already finished" in again.stdout and len(c.started()) == 8


@pytest.mark.slow
def test_the_guard_fails_workers_that_write_the_clients_output(tmp_path, make_cluster):
    """The negative control: with ``--shared-out`` the workers write into ``--out`` themselves, which the
    guard refuses (and, where hidden, the output is not even theirs to see): every case fails, recorded on
    the client with the guard's message; nothing of the workers' reaches the client's output."""
    sweep = _sweep_file(tmp_path, [1.0, 2.0], [2.0])
    c = make_cluster("cluster")
    c.start_workers(2)
    run = _command([str(sweep), "--out", str(c.out), "--scheduler", c.address, "--shared-out"])
    assert run.returncode == 1
    assert "0 computed, 0 already finished, 2 failed" in run.stdout
    for case in (c.out / "cases").iterdir():
        assert [p.name for p in case.iterdir()] == ["error.json"]
        err = json.loads((case / "error.json").read_text())
        assert err["type"] == "ForbiddenPathError" and CLIENT_OUT_ENV in err["message"]


@pytest.mark.slow
def test_a_case_that_raises_is_recorded_on_the_client_and_the_others_finish(tmp_path, make_cluster):
    sweep = _sweep_file(tmp_path, [1.0, FAIL_VELOCITY, 3.0], [2.0])
    c = make_cluster("cluster")
    c.start_workers(2)
    run = _command([str(sweep), "--out", str(c.out), "--scheduler", c.address])
    assert run.returncode == 1
    assert "2 computed, 0 already finished, 1 failed" in run.stdout
    assert "case 1 (sliding.velocity = 9, material.c = 2)" in run.stderr and "did not settle" in run.stderr
    rows = (c.out / "sweep.csv").read_text().splitlines()[1:]
    assert [r.split(",")[2] for r in rows] == ["ok", "failed", "ok"]
    failed = c.out / "cases" / rows[1].split(",")[1]
    err = json.loads((failed / "error.json").read_text())
    assert err["type"] == "NumericalError" and "run_scene" in err["traceback"]
    assert sorted(p.name for p in failed.iterdir()) == ["error.json"]
    assert len(c.started()) == 3  # a case that raised is recorded, not retried


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl is needed to make a test certificate")
def test_a_tls_scheduler_with_the_clients_certificate_from_the_environment(tmp_path, make_cluster):
    """A scheduler and a worker that speak only TLS (a self-signed certificate made here): the command
    reaches it through ``tls://`` with its certificate given in Dask's environment variables."""
    key, cert = tmp_path / "key.pem", tmp_path / "cert.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out",
                    str(cert), "-days", "1", "-subj", "/CN=127.0.0.1",
                    "-addext", "subjectAltName=IP:127.0.0.1"], check=True, capture_output=True, timeout=60)
    sweep = _sweep_file(tmp_path, [1.0, 2.0], [2.0])
    c = make_cluster("cluster", tls={"ca": str(cert), "cert": str(cert), "key": str(key)})
    c.start_workers(1)
    assert c.address.startswith("tls://")
    run = _command([str(sweep), "--out", str(c.out), "--scheduler", c.address],
                   env={"DASK_DISTRIBUTED__COMM__TLS__CA_FILE": str(cert),
                        "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": str(cert),
                        "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": str(key)})
    assert run.returncode == 0, run.stderr
    assert "2 computed, 0 already finished, 0 failed" in run.stdout and len(_finished(c.out)) == 2
    plain = _command([str(sweep), "--out", str(tmp_path / "plain"), "--scheduler", c.address])
    assert plain.returncode == 2 and "DASK_DISTRIBUTED__COMM__TLS__CA_FILE" in plain.stderr


# -- faults --------------------------------------------------------------------------------------------
def _wait(predicate, what: str, bound: float = BOUND) -> None:
    t0 = time.monotonic()
    while not predicate():
        if time.monotonic() - t0 > bound:
            raise AssertionError(f"waited {bound} s for {what}")
        time.sleep(0.02)


@pytest.mark.slow
def test_a_worker_killed_mid_case_is_retried_on_the_other(tmp_path, make_cluster):
    """SIGKILL to the worker process that is computing a case: Dask runs that case again on the other
    worker and the sweep finishes with every case."""
    sweep = _sweep_file(tmp_path, [1.0, 2.0], [2.0, 5.0])
    c = make_cluster("cluster", slow=1.0)
    c.start_workers(2)
    cmd = subprocess.Popen([sys.executable, "-m", "elastowear", "sweep", str(sweep), "--out", str(c.out),
                            "--scheduler", c.address, "--no-progress"], cwd=ROOT, text=True,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                           env={**os.environ, "PYTHONPATH": str(ROOT)})
    c.procs.append(cmd)
    _wait(lambda: c.started(), "a case to start")
    victim_case, victim = c.started()[0]
    os.kill(victim, signal.SIGKILL)
    out, err = cmd.communicate(timeout=BOUND)
    assert cmd.returncode == 0, err
    assert "4 computed, 0 already finished, 0 failed" in out
    runs = [pid for cid, pid in c.started() if cid == victim_case]
    assert len(runs) == 2 and runs[0] == victim and runs[1] != victim
    assert len(_finished(c.out)) == 4


@pytest.mark.slow
def test_a_killed_scheduler_exits_1_and_a_new_one_resumes(tmp_path, make_cluster):
    """SIGKILL to the scheduler mid-sweep: the command exits 1 within the bound, naming the scheduler; the
    cases finished until then are on the client; a rerun on a new scheduler computes only the others
    (the finished cases' files untouched)."""
    sweep = _sweep_file(tmp_path, [1.0, 2.0, 3.0], [2.0, 5.0])
    first = make_cluster("first", slow=0.5)
    first.start_workers(2)
    cmd = subprocess.Popen([sys.executable, "-m", "elastowear", "sweep", str(sweep), "--out",
                            str(first.out), "--scheduler", first.address, "--no-progress"], cwd=ROOT,
                           text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                           env={**os.environ, "PYTHONPATH": str(ROOT)})
    first.procs.append(cmd)
    _wait(lambda: len(_finished(first.out)) >= 2, "two finished cases")
    _kill_group(first.scheduler)
    t0 = time.monotonic()
    out, err = cmd.communicate(timeout=BOUND)
    assert cmd.returncode == 1, (out, err)
    assert time.monotonic() - t0 < 2 * sweep_cluster.CONNECT_TIMEOUT + 10
    assert f"--scheduler {first.address!r}: lost the connection to the scheduler" in err
    assert "Traceback" not in err
    done = _finished(first.out)
    assert 2 <= len(done) < 6
    first.close()

    second = make_cluster("second")
    second.start_workers(2)
    run = _command([str(sweep), "--out", str(second.out), "--scheduler", second.address])
    assert run.returncode == 0, run.stderr
    assert f"{6 - len(done)} computed, {len(done)} already finished, 0 failed" in run.stdout
    assert {cid for cid, _ in second.started()}.isdisjoint(done)
    after = _finished(second.out)
    assert len(after) == 6 and {k: after[k] for k in done} == done


# -- addresses ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("address", ["not a url", "tcp://", "tcp://host", "tcp://host:0", "tcp://host:70000",
                                     "http://host:8786", "tcp://a b:8786"])
def test_a_bad_address_is_one_line_and_exit_2(tmp_path, capsys, address):
    from elastowear.cli import main

    sweep = _sweep_file(tmp_path, [1.0], [2.0])
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out"), "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--scheduler {address!r}" in err and "tcp://HOST:PORT" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("address", "taken"), [("tcp://node17:8786", "tcp://node17:8786"),
                                                ("node17:8786", "tcp://node17:8786"),
                                                ("tcp://10.0.0.2:1", "tcp://10.0.0.2:1"),
                                                ("tcp://[::1]:8786", "tcp://[::1]:8786"),
                                                ("inproc://10.0.0.2/123/1", "inproc://10.0.0.2/123/1")])
def test_good_addresses(address, taken):
    assert sweep_cluster.check_address(address) == taken


def test_tls_needs_the_clients_certificates(monkeypatch):
    import dask

    with dask.config.set({"distributed.comm.tls.ca-file": None, "distributed.comm.tls.client.cert": None}):
        with pytest.raises(sweep_mod.SceneError, match="TLS__CA_FILE"):
            sweep_cluster.check_address("tls://node17:8786")
    given = {"distributed.comm.tls.ca-file": "ca.pem", "distributed.comm.tls.client.cert": "c.pem"}
    with dask.config.set(given):
        assert sweep_cluster.check_address("tls://node17:8786") == "tls://node17:8786"


def test_unreachable_scheduler_exits_1_after_the_timeout(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sweep_cluster, "CONNECT_TIMEOUT", 1)
    sweep = _sweep_file(tmp_path, [1.0], [2.0])
    port = _free_port()  # nothing listens there
    t0 = time.monotonic()
    assert sweep_mod.main([str(sweep), "--out", str(tmp_path / "out"), "--scheduler",
                           f"tcp://127.0.0.1:{port}", "--no-progress"]) == 1
    assert time.monotonic() - t0 < 8
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"--scheduler 'tcp://127.0.0.1:{port}': no scheduler answered within 1 s" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("content", "why"), [(None, "cannot read it"), ("{", "not a Dask scheduler file"),
                                              ('{"id": 1}', "not a Dask scheduler file"),
                                              ('{"address": "nowhere"}', "not a scheduler address")])
def test_a_bad_scheduler_file_is_exit_2(tmp_path, capsys, content, why):
    path = tmp_path / "scheduler.json"
    if content is not None:
        path.write_text(content)
    sweep = _sweep_file(tmp_path, [1.0], [2.0])
    assert sweep_mod.main([str(sweep), "--out", str(tmp_path / "out"), "--scheduler-file", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"--scheduler-file {str(path)!r}" in err and why in err


def test_scheduler_and_scheduler_file_exclude_each_other(tmp_path, capsys):
    sweep = _sweep_file(tmp_path, [1.0], [2.0])
    assert sweep_mod.main([str(sweep), "--scheduler", "tcp://h:1", "--scheduler-file", "f.json"]) == 2
    assert "allowed: one of them" in capsys.readouterr().err


# -- the client's side, in this process -----------------------------------------------------------------
def test_transferred_results_on_an_in_process_cluster(tmp_path):
    """Through an in-process cluster's scheduler address: the same code path as a remote one (each case a
    task returning bytes, the client writing them); equal to a serial run with the same kernel threads."""
    from distributed import LocalCluster

    sweep = _sweep_file(tmp_path, [1.0, 3.0], [2.0])
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as lc:
        assert sweep_mod.main([str(sweep), "--out", str(tmp_path / "dask"), "--scheduler",
                               lc.scheduler_address, "--no-progress"]) == 0
    assert sweep_mod.main([str(sweep), "--out", str(tmp_path / "serial"), "--serial", "--no-progress"]) == 0
    ids = sorted(p.name for p in (tmp_path / "serial" / "cases").iterdir())
    assert sorted(p.name for p in (tmp_path / "dask" / "cases").iterdir()) == ids
    for cid in ids:
        assert _data(tmp_path / "dask" / "cases" / cid) == _data(tmp_path / "serial" / "cases" / cid)


def test_write_case_is_all_or_nothing_and_refuses_paths(tmp_path):
    record = {"id": "abc", "status": "computed", "seconds": 0.1,
              "files": [("pressure.csv", b"x,p\n0.0,1.0\n"),
                        ("summary.json", b'{"files": ["pressure.csv"]}')]}
    bad = {**record, "files": [("../escape.csv", b"1"), ("summary.json", b"{}")]}
    with pytest.raises(ValueError, match="plain file name"):
        transfer.write_case(tmp_path, bad)
    assert sorted(os.listdir(tmp_path)) == [] and not (tmp_path.parent / "escape.csv").exists()
    with pytest.raises(ValueError, match="summary.json last"):
        transfer.write_case(tmp_path, {**record, "files": record["files"][::-1]})
    assert transfer.write_case(tmp_path, record)["status"] == "computed"
    assert sorted(os.listdir(tmp_path / "abc")) == ["pressure.csv", "summary.json"]
    assert (tmp_path / "abc" / "pressure.csv").read_bytes() == b"x,p\n0.0,1.0\n"
    failed = transfer.write_case(tmp_path, {"id": "def", "status": "failed", "seconds": 0.0, "files": None,
                                            "error": {"type": "E", "message": "m", "traceback": "t"}})
    assert failed["error"] == "E: m"
    assert json.loads((tmp_path / "def" / "error.json").read_text()) == {"id": "def", "type": "E",
                                                                         "message": "m", "traceback": "t"}
    # a finished case replaces an earlier error record at once
    assert transfer.write_case(tmp_path, {**record, "id": "def"})["status"] == "computed"
    assert sorted(os.listdir(tmp_path / "def")) == ["pressure.csv", "summary.json"]


def test_the_guard_refuses_paths_under_the_clients_output(tmp_path):
    """In a fresh interpreter (an audit hook stays for the process's life): with the guard installed,
    opening, creating or listing under the forbidden directory raises, the error is reported again by
    ``check`` even when the caller swallowed it, and other paths are untouched."""
    client_out = tmp_path / "client" / "out"
    client_out.mkdir(parents=True)
    out = str(client_out)
    code = f"""
import os, json
from elastowear.sweep import guard
guard.install()
seen = []
for what in ("open({out!r} + '/a.txt', 'w')", "os.mkdir({out!r} + '/d')", "os.listdir({out!r})",
             "open({str(tmp_path)!r} + '/ok.txt', 'w').close()",
             "os.replace({str(tmp_path)!r} + '/ok.txt', {out!r} + '/b')"):
    try:
        exec(what)
        seen.append("allowed")
    except guard.ForbiddenPathError:
        seen.append("refused")
try:
    guard.check()
    seen.append("clean")
except guard.ForbiddenPathError as exc:
    seen.append(str(exc).split(",")[0])
print(json.dumps(seen))
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT,
                         env={**os.environ, CLIENT_OUT_ENV: out, "PYTHONPATH": str(ROOT)})
    assert res.returncode == 0, res.stderr
    seen = json.loads(res.stdout.splitlines()[-1])
    assert seen[:5] == ["refused", "refused", "refused", "allowed", "refused"]
    assert seen[5].startswith("a sweep worker used 4 path(s) under the client's output")
    assert os.listdir(client_out) == [] and (tmp_path / "ok.txt").is_file()


def test_a_task_that_raises_each_try_fails_only_its_case(tmp_path, monkeypatch):
    """A task that raises as a whole (not a case error, which travels as a record) is run again
    :data:`elastowear.sweep.run.RETRIES` times, then recorded on its case by the client; the others
    finish. (An in-process cluster, so the substitute reaches its worker; its calls are counted in files.)"""
    from distributed import LocalCluster

    real = transfer.compute_case
    tries = tmp_path / "tries"
    tries.mkdir()

    def flaky(case_id, scene_data, threads=None):
        if scene_data["sliding"]["velocity"] == 3.0:
            (tries / f"{len(list(tries.iterdir()))}").touch()
            raise ConnectionResetError("the worker's disk went away")
        return real(case_id, scene_data, threads)

    monkeypatch.setattr(transfer, "compute_case", flaky)
    sweep = _sweep_file(tmp_path, [1.0, 3.0, 5.0], [2.0])
    out = tmp_path / "out"
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as lc:
        assert sweep_mod.main([str(sweep), "--out", str(out), "--scheduler", lc.scheduler_address,
                               "--no-progress"]) == 1
    assert len(list(tries.iterdir())) == 1 + sweep_mod.RETRIES
    rows = [r.split(",") for r in (out / "sweep.csv").read_text().splitlines()[1:]]
    assert [r[2] for r in rows] == ["ok", "failed", "ok"]
    assert rows[1][3] == "ConnectionResetError: the worker's disk went away"
    assert [p.name for p in (out / "cases" / rows[1][1]).iterdir()] == ["error.json"]


def test_the_slurm_example_asks_for_single_threaded_workers_and_dask_jobqueue(capsys):
    """``examples/cluster_slurm.py``: one worker process of one thread per core of a job, the kernel and
    BLAS threads set to 1 before the workers start; without dask-jobqueue it says how to install it."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("cluster_slurm", ROOT / "examples" / "cluster_slurm.py")
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    args = ex.build_parser().parse_args(["s.toml", "--cores", "16", "--queue", "compute"])
    options = ex.cluster_options(args)
    assert options["cores"] == options["processes"] == 16 and options["queue"] == "compute"
    assert "export ELASTOWEAR_THREADS=1" in options["job_script_prologue"]
    assert "export OMP_NUM_THREADS=1" in options["job_script_prologue"]
    with pytest.raises(SystemExit, match="--jobs 0"):
        ex.cluster_options(ex.build_parser().parse_args(["s.toml", "--jobs", "0"]))
    if importlib.util.find_spec("dask_jobqueue") is None:
        assert ex.main(["s.toml"]) == 2
        assert 'pip install "elastowear[cluster]"' in capsys.readouterr().err


@pytest.mark.slow
def test_the_guard_leaves_the_client_alone(tmp_path):
    """With the variable set in the client's own environment too, an ``--in-process`` sweep (its tasks
    run in the client's process) writes its output: the guard is for the workers."""
    sweep = _sweep_file(tmp_path, [1.0], [2.0])
    out = tmp_path / "client" / "out"
    res = subprocess.run([sys.executable, "-m", "elastowear", "sweep", str(sweep), "--out", str(out),
                          "--in-process", "--no-progress"], cwd=ROOT, capture_output=True, text=True,
                         timeout=BOUND, env={**os.environ, CLIENT_OUT_ENV: str(out), "PYTHONPATH": str(ROOT)})
    assert res.returncode == 0, res.stderr
    assert "1 computed" in res.stdout and len(_finished(out)) == 1
