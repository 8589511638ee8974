"""pytest plugin of the mutation driver (tools/mutation/run.py), loaded with ``-p mutation_plugin``.

* ``MUTATION_SELECT`` = a file of test node ids, one a line: only those tests run (in collection order).
* ``MUTATION_RECORD`` = a JSON file written at the end of the session: for each test its fixtures wider
  than a function (``baseid::name``; such a fixture runs in the setup of the first test that asks for it,
  so coverage charges its lines to that test alone) and the tests that failed.
* While a test runs, ``MUTATION_CONTEXT`` in the environment holds its node id: a subprocess measured by
  coverage (``patch = subprocess``, its ``context`` option reads the variable) charges its lines to the
  test that started it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

_record: dict[str, Any] = {"fixtures": {}, "failed": []}


def pytest_collection_modifyitems(config: Any, items: list[Any]) -> None:
    sel = os.environ.get("MUTATION_SELECT")
    if sel:
        wanted = set(Path(sel).read_text(encoding="utf-8").splitlines())
        keep = [it for it in items if it.nodeid in wanted]
        config.hook.pytest_deselected(items=[it for it in items if it.nodeid not in wanted])
        items[:] = keep
    if os.environ.get("MUTATION_RECORD"):
        for it in items:
            info = getattr(it, "_fixtureinfo", None)
            wide = []
            for name, defs in (info.name2fixturedefs.items() if info else []):
                d = defs[-1]
                scope = getattr(d, "scope", "function")
                if scope != "function":
                    wide.append(f"{d.baseid}::{name}")
            _record["fixtures"][it.nodeid] = sorted(wide)


def pytest_runtest_setup(item: Any) -> None:
    os.environ["MUTATION_CONTEXT"] = item.nodeid


def pytest_runtest_logreport(report: Any) -> None:
    if report.failed:
        _record["failed"].append(report.nodeid)


def pytest_sessionfinish(session: Any) -> None:
    os.environ.pop("MUTATION_CONTEXT", None)
    out = os.environ.get("MUTATION_RECORD")
    if out:
        Path(out).write_text(json.dumps(_record), encoding="utf-8")
