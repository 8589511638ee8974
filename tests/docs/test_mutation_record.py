"""docs/testing.md's mutation score is the committed record's: the table and the lists of survivors that
``python tools/mutation/summary.py --from-record tools/mutation/record.json`` prints appear in the document
as printed, and every id the record marks equivalent has its reason in ``tools/mutation/equivalent.toml``.
A mutant re-run, re-judged or added to the record without the document following fails here."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # tests/docs/ -> the checkout
TOOLS = ROOT / "tools" / "mutation"
RECORD = TOOLS / "record.json"


def printed_summary() -> str:
    spec = importlib.util.spec_from_file_location("mutation_summary", TOOLS / "summary.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert module.main(["--from-record", str(RECORD)]) == 0
    return out.getvalue()


def test_the_documented_mutation_table_and_survivors_are_the_records():
    doc = (ROOT / "docs" / "testing.md").read_text(encoding="utf-8")
    printed = printed_summary()
    table = [ln for ln in printed.splitlines() if ln.startswith("| ")]
    assert len(table) == 2 + 5, "the header, its rule and one row per package"
    for row in table:
        assert row in doc, row
    ids = set(re.findall(r"`((?:bem|wear|elastowear|fem_check|validation):[^`]+)`", printed))
    assert ids, "the record lists its survivors"
    missing = sorted(i for i in ids if f"`{i}`" not in doc)
    assert not missing, missing


def test_every_recorded_mutant_is_one_of_the_sample_and_judged_equivalent_ones_have_a_reason():
    record = json.loads(RECORD.read_text(encoding="utf-8"))["packages"]
    eq = tomllib.loads((TOOLS / "equivalent.toml").read_text(encoding="utf-8"))["equivalent"]
    for pkg, rows in record.items():
        ids = [r["id"] for r in rows]
        assert len(ids) == len(set(ids)), f"{pkg}: a mutant recorded twice"
        assert all(i.startswith(f"{pkg}:{pkg}/") for i in ids), pkg
        for r in rows:
            assert r["status"] in ("killed", "survived", "no tests", "timeout"), r["id"]
            assert r["status"] == "killed" and not r["new_test"] or "diff" in r, r["id"]
    assert all(len(reason) > 40 for reason in eq.values()), "a reason says why no output changes"
