"""The table of docs/testing.md's mutation score, from results files of tools/mutation/run.py or from the
committed record of them.

    python tools/mutation/summary.py RUN.json [RUN2.json ...] --rerun RERUN.json [...] --since REV \
        [--record tools/mutation/record.json]
    python tools/mutation/summary.py --from-record tools/mutation/record.json

``RUN`` files hold the sampled runs (one or more packages each); ``--rerun`` files hold re-runs of
survivors after tests were written for them (``--replay`` or ``--only`` runs; the last file naming a
mutant wins): a survivor killed there counts as "killed by a test written for it", one whose edit no
longer applies to the current source as "stale". ``--since REV``: the test functions added after the
commit REV are the tests written for survivors; a mutant of a run that one of them killed (the first
failure) counts the same, not as killed by the sampled suite. Equivalent mutants come from
equivalent.toml. ``--record`` writes the merged outcomes (each mutant's status, its first failure, its diff
unless the sampled suite killed it, and its re-run) as one JSON file that ``--from-record`` reads back
without the results files or the history. Prints the Markdown table and the lists of survivors.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import tomllib
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ORDER = ("bem", "wear", "elastowear", "fem_check", "validation")
SURVIVED = ("survived", "no tests")


def _outcomes(files: list[str]) -> dict[str, dict[str, dict]]:
    out: dict[str, dict[str, dict]] = {}
    for f in files:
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


def merge(runs: list[str], reruns: list[str], since: str | None) -> dict[str, list[dict[str, Any]]]:
    """Per package, in the order sampled: each mutant's id, status, selection, first failure, whether that
    failure is a test written for survivors (``new_test``), its diff (unless the sampled suite killed it)
    and its re-run (``rerun``: status and first failure), if any."""
    fresh = new_tests(since) if since else set()
    sampled, again = _outcomes(runs), _outcomes(reruns)
    record: dict[str, list[dict[str, Any]]] = {}
    for pkg in [p for p in ORDER if p in sampled]:
        rows = []
        for o in sampled[pkg].values():
            row = {k: o[k] for k in ("id", "status", "selection")} | {"detail": o.get("detail", "")}
            row["new_test"] = o["status"] == "killed" and _killed_by(o, fresh)
            if o["status"] != "killed" or row["new_test"]:
                row["diff"] = o["diff"]
            r = again.get(pkg, {}).get(o["id"])
            if r is not None and "diff" in row:
                row["rerun"] = {"status": r["status"], "detail": r.get("detail", "")}
            rows.append(row)
        record[pkg] = rows
    return record


def table(record: dict[str, list[dict[str, Any]]], eq: dict[str, str]) -> tuple[list[str], dict[str, list]]:
    """The Markdown rows and the lists (killed by new tests, equivalent, stale, open) of a record."""
    rows = ["| package | selection: coverage / fallback / no tests | mutants | killed by the sampled suite | "
            "timeout | survived | of them equivalent | killed by a test written for it | stale | open | "
            "score of the sampled suite | score with those tests |", "|" + " --- |" * 12]
    lists: dict[str, list] = {"new": [], "equivalent": [], "stale": [], "open": []}
    for pkg in [p for p in ORDER if p in record]:
        oc = record[pkg]
        rerun_killed = [o for o in oc if o.get("rerun", {}).get("status") == "killed"]
        # a timeout is undecided unless its re-run decides it
        t = sum(o["status"] == "timeout" and o not in rerun_killed for o in oc)
        surv = [o for o in oc if o["status"] in SURVIVED or o["new_test"]
                or (o["status"] == "timeout" and o in rerun_killed)]
        k = sum(o["status"] == "killed" for o in oc) - sum(o["new_test"] for o in oc)
        e = [o for o in surv if o["id"] in eq]
        rest = [o for o in surv if o["id"] not in eq]
        new = [o for o in rest if o["new_test"] or o.get("rerun", {}).get("status") == "killed"]
        stale = [o for o in rest if o not in new and o.get("rerun", {}).get("status") == "stale"]
        still = [o for o in rest if o not in new and o not in stale]
        sel = "{} / {} / {}".format(*(sum(o.get("selection") == w for o in oc)
                                      for w in ("coverage", "fallback", "none")))
        decided = len(oc) - t - len(e) - len(stale)
        rows.append(f"| {pkg} | {sel} | {len(oc)} | {k} | {t} | {len(surv)} | {len(e)} | {len(new)} | "
                    f"{len(stale)} | {len(still)} | {k}/{decided} = {k / decided:.2f} | "
                    f"{k + len(new)}/{decided} = {(k + len(new)) / decided:.2f} |")
        lists["new"] += [f"`{pkg}:{o['id'].split(':', 1)[1]}`" for o in new]
        lists["equivalent"] += [f"`{o['id']}`" for o in e]
        lists["stale"] += [f"* `{o['id']}`: {_first_line(o['diff'])}" for o in stale]
        lists["open"] += [f"* `{o['id']}` ({o.get('rerun', o)['status']}): {_first_line(o['diff'])}"
                          for o in still]
        lists["open"] += [f"* `{o['id']}` (timeout, undecided)" for o in oc
                          if o["status"] == "timeout" and o not in rerun_killed]
    return rows, lists


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*")
    ap.add_argument("--rerun", nargs="*", default=[])
    ap.add_argument("--since", help="the commit before the tests written for survivors")
    ap.add_argument("--record", help="write the merged outcomes to this JSON file")
    ap.add_argument("--from-record", help="read the merged outcomes from this JSON file")
    args = ap.parse_args(argv)
    if args.from_record:
        record = json.loads(Path(args.from_record).read_text(encoding="utf-8"))["packages"]
    else:
        record = merge(args.runs, args.rerun, args.since)
    if args.record:
        Path(args.record).write_text(json.dumps({"packages": record}, indent=0) + "\n", encoding="utf-8")
    eq = tomllib.loads((HERE / "equivalent.toml").read_text(encoding="utf-8")).get("equivalent", {})
    rows, lists = table(record, eq)
    print("\n".join(rows))
    print("\nKilled by a test written for it: " + ", ".join(lists["new"]) + ".")
    print("\nEquivalent (tools/mutation/equivalent.toml): " + ", ".join(lists["equivalent"]) + ".")
    print("\nStale (the survivor's lines are no longer in the source):\n" + "\n".join(lists["stale"]))
    print("\nOpen:\n" + "\n".join(lists["open"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
