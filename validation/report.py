"""``elastowear validate [--quick | --stress-test] [--out DIR] [--only KEY ...] [--force]``.

Writes ``DIR/report.md`` (Markdown with the PNG figures), the PNGs, and ``DIR/report.json`` (every figure
with its checks, tolerances, tolerance bases and the command that reproduces it), all-or-nothing (a
crashed or interrupted run leaves no directory that looks complete; an existing non-empty DIR is not
replaced without ``--force``). Exit status 0 when every check passes, 1 when any fails, 2 on bad options
or an existing output.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from elastowear.options import OptionParser
from elastowear.output.files import OutputError, OutputExistsError, RunDirectory, write_text_atomic
from validation import (
    cases,
    convergence,
    elastic,
    figures,
    layers,
    merged,
    multi,
    slowtests,
    stress_test,
    summits,
    viscoelastic,
    wearcheck,
)
from validation.checks import Figure

Builder = Callable[[cases.Mode, Path], list[Figure]]

#: Report items: key -> builder, in report order. ``QUICK`` is the subset of ``--quick``.
BUILDERS: dict[str, Builder] = {
    "hertz": elastic.comparison,
    "convergence": convergence.study,
    "limits": viscoelastic.limits,
    "friction_asymptotes": viscoelastic.asymptotes,
    "mu_deborah": viscoelastic.mu_deborah,
    "multi_loads": multi.loads,
    "long_range": multi.long_range,
    "multi_stress": multi.stress,
    "merged_contacts": merged.section,
    "wear_kinetics": wearcheck.kinetics,
    "wear_laws": wearcheck.laws,
    "paper_fig2": figures.fig2,
    "paper_fig3_4": figures.fig3_4,
    "paper_fig5_6": figures.fig5_6,
    "summits_vs_full": summits.section,
    "layers_bem_fem": layers.section,
    "stress_test_quick": lambda mode, out: stress_test.stress_test(True, out),
    "slow_tests": slowtests.slow_tests,
}
QUICK = tuple(k for k in BUILDERS if k not in ("paper_fig5_6", "slow_tests"))
STRESS = {"stress_test": lambda mode, out: stress_test.stress_test(False, out)}


def command(key: str, mode: cases.Mode, stress: bool) -> str:
    """The command that reproduces report item ``key``."""
    if stress:
        return "elastowear validate --stress-test --out DIR"
    return f"elastowear validate{mode.flag} --only {key} --out DIR"


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v).replace("|", "\\|")


def _table(rows: list[dict]) -> list[str]:
    if not rows:
        return []
    keys = list(dict.fromkeys(k for r in rows for k in r))
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    out += ["| " + " | ".join(_fmt(r.get(k, "")) for k in keys) + " |" for r in rows]
    return out + [""]


def markdown(figs: list[Figure], title: str, argv: list[str], seconds: float) -> str:
    """The report as Markdown."""
    n_checks = sum(len(f.checks) for f in figs)
    n_fail = sum(not c.passed for f in figs for c in f.checks)
    lines = [
        f"# {title}",
        "",
        f"Command: `elastowear validate {' '.join(argv)}` ({seconds:.1f} s). "
        f"{n_checks} checks, {n_fail} failed: **{'PASS' if n_fail == 0 else 'FAIL'}**.",
        "",
        "Tolerance rules (validation/checks.py): Richardson = SAFETY (2) x |q_h - q_2h|/(2^p - 1) at the "
        "theoretical order p, guarded by the next coarser pair; fitted orders must reach the theoretical "
        "order minus 0.3; exact results at a multiple of the solver tolerance or of rounding.",
        "",
    ]
    section = None
    for f in figs:
        if f.section != section:
            section = f.section
            lines += [f"## {section}", ""]
        lines += [
            f"### {f.title} ({'pass' if f.passed else 'FAIL'})",
            "",
            f"Reproduce: `{f.command}` ({f.seconds:.1f} s)",
            "",
        ]
        if f.png:
            lines += [f"![{f.title}]({f.png})", ""]
        if f.text:
            lines += [f.text, ""]
        if f.checks:
            lines += [
                "| check | value | reference | error | tolerance | unit | pass | tolerance basis |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for c in f.checks:
                ref = "" if c.reference is None else _fmt(c.reference)
                op = "<=" if c.kind == "max" else ">="
                lines.append(
                    f"| {_fmt(c.name)} | {_fmt(c.value)} | {ref} | {c.error:.3g} | {op} "
                    f"{c.tolerance:.3g} | {c.unit} | {'yes' if c.passed else '**NO**'} | "
                    f"{_fmt(c.basis)} |"
                )
            lines.append("")
        lines += _table(f.table)
    return "\n".join(lines) + "\n"


def build(
    keys: Sequence[str],
    builders: dict[str, Builder],
    mode: cases.Mode,
    out: Path,
    stress: bool,
    log: Callable[[str], None],
) -> list[Figure]:
    """Run the builders ``keys`` into ``out``; returns the figures with their commands and timings."""
    figs: list[Figure] = []
    for key in keys:
        t0 = time.perf_counter()
        made = builders[key](mode, out)
        dt = time.perf_counter() - t0
        for f in made:
            f.command = command(key, mode, stress)
            f.seconds = dt / len(made)
            figs.append(f)
            fails = sum(not c.passed for c in f.checks)
            log(f"  {f.key}: {len(f.checks)} checks, {fails} failed ({dt / len(made):.1f} s)")
    return figs


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``elastowear validate``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = OptionParser(prog="elastowear validate", description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="the subset run by the test suite")
    g.add_argument("--stress-test", action="store_true", help="the numerical stress test only")
    ap.add_argument("--out", default="validation-report", metavar="DIR", help="output directory")
    ap.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="KEY",
        help=f"only these report items (repeatable): {', '.join(BUILDERS)}",
    )
    ap.add_argument("--force", action="store_true", help="replace a non-empty output directory")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return 0 if exc.code in (0, None) else 2
    mode = cases.Mode(quick=args.quick)
    builders = STRESS if args.stress_test else BUILDERS
    keys = list(STRESS) if args.stress_test else list(QUICK if args.quick else BUILDERS)
    if args.only:
        bad = [k for k in args.only if k not in builders]
        if bad:
            print(
                f"elastowear validate: --only {bad[0]!r}: unknown; allowed: {', '.join(builders)}",
                file=sys.stderr,
            )
            return 2
        keys = [k for k in builders if k in args.only]

    def log(msg: str) -> None:
        print(msg, file=sys.stderr)

    title = (
        "elastowear numerical stress test"
        if args.stress_test
        else f"elastowear validation report{' (quick)' if args.quick else ''}"
    )
    t0 = time.perf_counter()
    try:
        with RunDirectory(args.out, args.force) as rd:
            log(f"{title} -> {args.out}")
            figs = build(keys, builders, mode, rd.path, args.stress_test, log)
            seconds = time.perf_counter() - t0
            passed = all(f.passed for f in figs)
            doc = {
                "title": title,
                "command": "elastowear validate " + " ".join(argv),
                "passed": passed,
                "seconds": seconds,
                "figures": [f.to_json() for f in figs],
                # the manifest: what this report directory holds (`--force` replaces only such a directory)
                "files": sorted({*os.listdir(rd.path), "report.md", "report.json"}),
            }
            write_text_atomic(rd.path / "report.md", markdown(figs, title, argv, seconds))
            write_text_atomic(rd.path / "report.json", json.dumps(doc, indent=1, allow_nan=False) + "\n")
            rd.commit()
    except (OutputExistsError, OutputError) as exc:
        print(f"elastowear validate: {exc}", file=sys.stderr)
        return 2
    n_fail = sum(not c.passed for f in figs for c in f.checks)
    print(
        f"{title}: {sum(len(f.checks) for f in figs)} checks, {n_fail} failed, {seconds:.1f} s; "
        f"report in {args.out}/report.md"
    )
    return 0 if passed else 1
