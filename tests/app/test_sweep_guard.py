"""The worker-side guard of a sweep (:mod:`elastowear.sweep.guard`) when the forbidden directory changes in
a worker's life: the audit hook is installed once per process, and a later install with another value of
:data:`elastowear.sweep.guard.CLIENT_OUT_ENV` moves the refusal to the new directory."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from elastowear.sweep.guard import CLIENT_OUT_ENV

ROOT = Path(__file__).resolve().parents[2]


def test_a_changed_client_directory_takes_the_place_of_the_old_one(tmp_path):
    """In a fresh interpreter (an audit hook stays for the process's life): installed for ``first``, then
    again for ``second``: writing under ``second`` is refused, under ``first`` allowed again."""
    first, second = tmp_path / "first", tmp_path / "second"
    first.mkdir()
    second.mkdir()
    code = f"""
import json, os
from elastowear.sweep import guard
guard.install()
os.environ[guard.CLIENT_OUT_ENV] = {str(second)!r}
guard.install()
seen = []
for path in ({str(first / "a.txt")!r}, {str(second / "b.txt")!r}):
    try:
        open(path, "w").close()
        seen.append("allowed")
    except guard.ForbiddenPathError as exc:
        seen.append(str(exc))
print(json.dumps(seen))
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT,
                         env={**os.environ, CLIENT_OUT_ENV: str(first), "PYTHONPATH": str(ROOT)})
    assert res.returncode == 0, res.stderr
    seen = json.loads(res.stdout.splitlines()[-1])
    assert seen[0] == "allowed" and (first / "a.txt").is_file()
    refused = f"open {str(second / 'b.txt')!r}: a sweep worker used a path under the client's output "
    assert seen[1].startswith(f"{refused}directory {str(second)!r}")
    assert os.listdir(second) == []
