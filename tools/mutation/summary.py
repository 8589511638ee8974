"""The table of docs/testing.md's mutation score from results files of tools/mutation/run.py.

    python tools/mutation/summary.py RUN.json [RUN2.json ...] --rerun RERUN.json [...]

``RUN`` files hold the sampled runs (one or more packages each); ``--rerun`` files hold ``--only`` runs of
survivors after tests were written for them: a survivor killed there counts as "killed by a test written
for it". ``--since REV``: the test functions added after the commit REV are the tests written for
survivors; a mutant of a run that one of them killed (the first failure) counts the same, not as killed by
the sampled suite. Equivalent mutants come from equivalent.toml. Prints the Markdown table and the
survivors.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ("bem", "wear", "elastowear", "fem_check", "validation")


def _outcomes(files: list[str]) -> dict[str, dict[str, dict]]:
    out: dict[str, dict[str, dict]] = {}
    for f in files:
        if not Path(f).exists():
            continue
        for pkg, v in json.loads(Path(f).read_text(encoding="utf-8"))["packages"].items():
            for o in v["outcomes"]:
                out.setdefault(pkg, {})[o["id"]] = o
    return out


def new_tests(rev: str) -> set[str]:
    """``file::function`` of the test functions added to ``tests/`` since the commit ``rev``."""
    root = HERE.parents[1]
    diff = subprocess.run(["git", "diff", "-U0", rev, "--", "tests/"], cwd=root, check=True,
                          capture_output=True, text=True).stdout
    added: set[str] = set()
    removed: set[str] = set()
    path = ""
    for line in diff.splitlines():
        if line.startswith("+++ b/"):
            path = line[6:]
        m = re.match(r"([+-])def (test_\w+)", line)
        if m and path:
            (added if m.group(1) == "+" else removed).add(f"{path}::{m.group(2)}")
    return added - removed  # a changed signature is not a new test


def _killed_by(o: dict, new: set[str]) -> bool:
    """Whether the first failing test of a killed mutant is one of ``new``."""
    m = re.search(r"(?:FAILED|ERROR) (\S+?)(?:\[| |$)", o.get("detail", ""))
    return m is not None and m.group(1).split("[")[0] in new


def _first_line(diff: str) -> str:
    minus = [ln[1:].strip() for ln in diff.splitlines() if ln.startswith("-") and not ln.startswith("---")]
    plus = [ln[1:].strip() for ln in diff.splitlines() if ln.startswith("+") and not ln.startswith("+++")]
    return f"`{(minus or [''])[0][:90]}` -> `{(plus or ['(removed)'])[0][:90]}`"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--rerun", nargs="*", default=[])
    ap.add_argument("--since", help="the commit before the tests written for survivors")
    args = ap.parse_args(argv)
    fresh = new_tests(args.since) if args.since else set()
    eq = tomllib.loads((HERE / "equivalent.toml").read_text(encoding="utf-8")).get("equivalent", {})
    runs, reruns = _outcomes(args.runs), _outcomes(args.rerun)
    rows = ["| package | selection: coverage / fallback / no tests | mutants run | killed | timeout | "
            "survived | of them equivalent | killed by a test written for it | open | score of the sampled "
            "suite | score with those tests |", "|" + " --- |" * 11]
    killed_new, opened, equivalent = [], [], []
    for pkg in [p for p in ORDER if p in runs]:
        oc = list(runs[pkg].values())
        n = len(oc)
        by_new = [o for o in oc if o["status"] == "killed" and _killed_by(o, fresh)]
        k = sum(o["status"] == "killed" for o in oc) - len(by_new)
        t = sum(o["status"] == "timeout" for o in oc)
        surv = [o for o in oc if o["status"] in ("survived", "no tests")] + by_new
        e = [o for o in surv if o["id"] in eq]
        new = [o for o in surv if o["id"] not in eq and (o in by_new or reruns.get(pkg, {}).get(
            o["id"], {}).get("status") == "killed")]
        still = [o for o in surv if o not in e and o not in new]
        sel = "{} / {} / {}".format(*(sum(o.get("selection") == w for o in oc)
                                      for w in ("coverage", "fallback", "none")))
        decided = n - t - len(e)
        rows.append(f"| {pkg} | {sel} | {n} | {k} | {t} | {len(surv)} | {len(e)} | {len(new)} | "
                    f"{len(still)} | {k}/{decided} = {k / decided:.2f} | {k + len(new)}/{decided} = "
                    f"{(k + len(new)) / decided:.2f} |")
        killed_new += [f"* `{o['id']}`" for o in new]
        equivalent += [f"* `{o['id']}`: {eq[o['id']]}" for o in e]
        opened += [f"* `{o['id']}` ({o['status']}): {_first_line(o['diff'])}" for o in still]
        opened += [f"* `{o['id']}` (timeout, undecided)" for o in oc if o["status"] == "timeout"]
    print("\n".join(rows))
    print("\nKilled by a test written for it (re-run with --only ID):\n" + "\n".join(killed_new))
    print("\nEquivalent (tools/mutation/equivalent.toml):\n" + "\n".join(equivalent))
    print("\nOpen:\n" + "\n".join(opened))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
