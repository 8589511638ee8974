"""Hand-written faults that a mutation tool cannot express: each is applied to the source in a
temporary copy of the repository, the tests that guard against it are run there, and the suite must fail.

Not collected by pytest (the name does not start with ``test_``) and not run in CI: it takes minutes.

    python tools/faults.py            # baseline (unmutated copy must pass), then every fault; prints a table
    python tools/faults.py --list     # the faults and their tests
    python tools/faults.py --only wake_rule_off atomic_plain_write

Each fault is a set of exact text replacements (each ``old`` must occur exactly once, otherwise the fault
is reported as "does not apply": the code it targets has changed and the fault needs updating). The copy
keeps modification times, so the numba caches of unchanged modules stay valid. Exit status 0 when the
baseline passes and every fault makes its tests fail.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Fault:
    """``edits``: (old, new) replacements in the file ``path`` (relative to the repository)."""

    key: str
    what: str
    path: str
    edits: tuple[tuple[str, str], ...]
    tests: tuple[str, ...]


FAULTS = (
    Fault(
        "profile_first_patch",
        "sigma_p(z) evaluated over the first pressure patch only",
        "bem/stress/derived.py",
        (("    lat = merge_patches(patches)\n    nx = lat.p.shape[0]",
          "    lat = merge_patches(patches if isinstance(patches, PressurePatch) else patches[:1])\n"
          "    nx = lat.p.shape[0]"),),
        ("tests/stress/test_stress_multi.py",),
    ),
    Fault(
        "wake_rule_off",
        "long range: the wake rule disabled (wake pairs coupled by Chebyshev)",
        "bem/operator/contact_operator.py",
        (("            near |= behind & overlap_y\n", "            near |= behind & overlap_y & False\n"),),
        ("tests/bem/test_operators.py",),
    ),
    Fault(
        "grid_wake_pairs_off",
        "precorrected grid: the isotropic grid of a delayed kernel without its wake pairs (left to the grid)",
        "bem/operator/contact_operator.py",
        (("        if wake:\n", "        if False:\n"),),
        ("tests/bem/test_operators.py::test_grid_far_field_against_the_exact_field",),
    ),
    Fault(
        "near_pairs_one_way",
        "precorrected grid: near pairs coupled exactly in one direction only (the other left to the grid)",
        "bem/operator/contact_operator.py",
        (("        tgt, src = [own, a, c], [own, c, a]\n", "        tgt, src = [own, a], [own, c]\n"),),
        ("tests/bem/test_operators.py::test_close_regions_are_coupled_exactly_both_ways",),
    ),
    Fault(
        "stale_start_residual",
        "fast solver: the complementarity check's product reused as the next start's residual after cells "
        "left the active set (their pressure is then missing from it)",
        "bem/solver/active_set.py",
        (("        w_next = _gather(w, masks) if n_neg == 0 else None\n",
          "        w_next = _gather(w, masks)\n"),),
        ("tests/bem/test_asperity_systems.py::test_products_per_active_set_iteration_and_the_same_solution_without"
         "_their_reuse",),
    ),
    Fault(
        "check_product_not_reused",
        "GMRES: the true-residual check of a converged cycle by its own product, not the caller's",
        "bem/solver/gmres.py",
        (("            r = b - (check if check is not None and presid <= ptol else matvec)(x)\n",
          "            r = b - matvec(x)\n"),),
        ("tests/bem/test_gmres.py",
         "tests/bem/test_asperity_systems.py::test_products_per_active_set_iteration_and_the_same_solution_without"
         "_their_reuse"),
    ),
    Fault(
        "multi_solve_crash",
        "every viscoelastic multi-asperity solve crashes with a shape error",
        "bem/solver/contact.py",
        (("    plan = plan_regions(material, radius, centres, load, cells=cells, half_width=half_width,\n",
          "    if len(np.atleast_2d(centres)) > 1 and velocity > 0 and not material.is_elastic:\n"
          "        raise ValueError('operands could not be broadcast together with shapes (3,) (4,)')\n"
          "    plan = plan_regions(material, radius, centres, load, cells=cells, half_width=half_width,\n"),),
        ("tests/validation/test_validation.py::test_multi_asperity_force_balance",
         "tests/validation/test_validation.py::test_hard_cases_reach_the_solver_and_converge"),
    ),
    Fault(
        "hard_cases_not_summed_directly",
        "stress test: the hard cases re-checked by a rebuilt operator, not by direct summation of the kernel "
        "(the planner refuses no scene a priori, so every hard case reaches the solver)",
        "validation/stress_test.py",
        (("DIRECT_LIMIT = 40_000_000\n", "DIRECT_LIMIT = 0\n"),),
        ("tests/validation/test_validation.py::test_hard_cases_reach_the_solver_and_converge",),
    ),
    Fault(
        "table_kernel_error",
        "cached influence table: delayed kernel 1e-4 too large (solver and operator re-check share it)",
        "bem/operator/influence.py",
        (("            lambda ell: delayed_table(h, ell, mx, my),",
          "            lambda ell: 1.0001 * delayed_table(h, ell, mx, my),"),),
        ("tests/bem/test_contact_viscoelastic.py::test_dense_and_fast_agree_viscoelastic_row",
         "tests/validation/test_validation.py::test_multi_asperity_force_balance",
         "tests/validation/test_validation.py::test_direct_recheck_sees_a_kernel_error"),
    ),
    Fault(
        "atomic_plain_write",
        "output files written in place (no temporary file and rename)",
        "elastowear/output/files.py",
        (('    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)\n',
          '    with open(path, "wb") as fh:\n        write(fh)\n    return\n'
          '    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)\n'),),
        ("tests/app/test_output.py",),
    ),
    Fault(
        "rundir_in_place",
        "run directory: results written straight into --out (no hidden partial directory)",
        "elastowear/output/files.py",
        (('self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.partial-",\n'
          '                                                  dir=self.target.parent))',
          "self.target.mkdir(exist_ok=True); self.path = self.target"),
         ('        """Move the finished directory into place (replacing an old one only if ``force``)."""\n',
          '        """Move the finished directory into place (replacing an old one only if ``force``)."""\n'
          "        if self.path == self.target:\n"
          "            self.committed = True\n            return self.target\n")),
        ("tests/app/test_output.py::test_kill_9_during_run_leaves_no_result_directory",),
    ),
    Fault(
        "predictor_misplaced",
        "nested iteration: the coarse prediction prolonged with a sign error (lost)",
        "bem/solver/contact.py",
        (("            ix = np.rint((x - patch.x0) / patch.h).astype(int)",
          "            ix = np.rint((patch.x0 - x) / patch.h).astype(int)"),),
        ("tests/bem/test_contact_viscoelastic.py::test_nested_iteration_predictor_same_answer_fewer_iterations",),
    ),
    Fault(
        "pipeline_nu",
        "pipeline: the stress profile evaluated with nu = 0.5 instead of the scene's (-2.3 % on Hertz)",
        "elastowear/pipeline.py",
        (("grouped_reduced_stress_profile(sol.patches, scene.material.nu, chunk, y=track,",
          "grouped_reduced_stress_profile(sol.patches, 0.5, chunk, y=track,"),),
        ("tests/app/test_pipeline.py::test_end_to_end_single_sphere",),
    ),
    Fault(
        "xz_surface_offset",
        "pipeline: the XZ plane's surface row moved to 1e-6 of its depth (sigma_zz no longer -p)",
        "elastowear/pipeline.py",
        (("    return x, np.linspace(0.0, depth, XZ_DEPTHS)",
          "    return x, np.maximum(np.linspace(0.0, depth, XZ_DEPTHS), 1e-6 * depth)"),),
        ("tests/app/test_pipeline.py::test_xz_plane_without_profile",),
    ),
    Fault(
        "peak_stress_plus_0.3pct",
        "profile: max sigma_p 0.3 % too high (synthetic: the size a 5e-3 tolerance would let through)",
        "bem/stress/derived.py",
        (("        return float(self.sigma_max[self._k])",
          "        return float(1.003 * self.sigma_max[self._k])"),),
        ("tests/stress/test_stress_viscoelastic.py",),
    ),
    Fault(
        "fem_peak_plus_0.2pct",
        "FEM: pressure peak 0.2 % too high (synthetic: outside the 1.4e-3 bound at 32/a)",
        "fem_check/solver.py",
        (("        max_pressure=float(np.max(lam)),", "        max_pressure=float(1.002 * np.max(lam)),"),),
        ("tests/fem_check/test_fem_hertz.py::test_point_values_within_converging_norms",),
    ),
    Fault(
        "fem_depth_plus_2pct",
        "FEM: depth of the max von Mises 2 % too deep (three meshes: bound 2e-3 a)",
        "fem_check/solver.py",
        (("        max_reduced_stress=prof.max_value,\n        depth_of_max=prof.max_depth,\n"
          "        dofs=disc.dofs,\n        iterations=iterations,",
          "        max_reduced_stress=prof.max_value,\n        depth_of_max=1.02 * prof.max_depth,\n"
          "        dofs=disc.dofs,\n        iterations=iterations,"),),
        ("tests/validation/test_validation.py::test_validate_quick_passes_and_reports_every_tolerance",),
    ),
    Fault(
        "slow_tests_not_in_validate",
        "full validate no longer runs the tests marked slow",
        "validation/report.py",
        (('    "slow_tests": slowtests.slow_tests,\n', ""),),
        ("tests/validation/test_validation.py::test_full_validate_runs_the_slow_tests",),
    ),
    Fault(
        "parquet_rows_reversed",
        "sweep table: Parquet rows written in reverse order",
        "elastowear/sweep/table.py",
        (("pa.Table.from_pylist([dict(r) for r in table])",
          "pa.Table.from_pylist([dict(r) for r in table][::-1])"),),
        ("tests/app/test_sweep.py::test_parquet_matches_csv",),
    ),
    Fault(
        "ridge_owner_first",
        "envelope ridge: a cell on the ridge counts wholly for the first sphere (not half each)",
        "bem/plan/regions.py",
        (("            tie[same] = q\n", "            tie[same] = -1\n"),),
        ("tests/bem/test_asperity_systems.py::"
         "test_merging_contacts_are_symmetric_and_equal_the_dense_single_region",),
    ),
    Fault(
        "one_box_preconditioner",
        "fast solver: one preconditioner box around all active cells (not one per contact component)",
        "bem/solver/active_set.py",
        (("            inverse = ComponentPreconditioner(self.op, masks, coupled=self.op.symmetric,\n"
          "                                              previous=self.inverse)\n",
          "            inverse = aso.precondition\n"),),
        ("tests/bem/test_asperity_systems.py::test_separate_contacts_in_one_region_need_few_gmres_iterations",
         "tests/bem/test_asperity_systems.py::test_far_apart_contacts_in_one_fft_cluster_need_few_gmres_iterations"),
    ),
    Fault(
        "coupling_sign",
        "preconditioner: the components' coupling added with the wrong sign (their settlement doubled)",
        "bem/solver/precondition.py",
        (("        return z - self.response * y[self.box]\n",
          "        return z + self.response * y[self.box]\n"),),
        ("tests/bem/test_precondition.py::"
         "test_the_coupling_of_the_components_captures_the_field_s_collective_settlement",
         "tests/bem/test_asperity_systems.py::test_the_components_coupling_gives_the_same_solution_on_a_100_asperity_field"),
    ),
    Fault(
        "coupling_border_identity",
        "fast solver: with the components' coupling, the border preconditioned by the identity, not its "
        "Schur complement",
        "bem/solver/active_set.py",
        (("        if right:\n            # the border's Schur complement",
          "        if False:\n            # the border's Schur complement"),),
        ("tests/bem/test_asperity_systems.py::test_the_components_coupling_gives_the_same_solution_on_a_100_asperity_field",),
    ),
    Fault(
        "exact_block_transposed",
        "exact blocks: each block built transposed (the adjoint's block of the non-symmetric operator)",
        "bem/solver/precondition.py",
        (("table.take(key[:, None] - key[None, :] + centre)",
          "table.take(key[None, :] - key[:, None] + centre)"),),
        ("tests/bem/test_precondition.py::"
         "test_exact_blocks_invert_each_component_s_own_block_of_the_viscoelastic_operator",),
    ),
    Fault(
        "exact_blocks_never_reused",
        "exact blocks: every active set factors all its blocks anew",
        "bem/solver/precondition.py",
        (("            lu = known.get(name)\n", "            lu = None\n"),),
        ("tests/bem/test_precondition.py::test_exact_block_factors_are_reused_for_unchanged_components_only",),
    ),
    Fault(
        "exact_blocks_left_preconditioned",
        "fast solver: with exact blocks GMRES stays left-preconditioned",
        "bem/solver/active_set.py",
        (("        right = coupled or (components and inverse.exact is not None)\n",
          "        right = coupled\n"),),
        ("tests/bem/test_asperity_systems.py::"
         "test_exact_component_blocks_halve_the_products_of_a_viscoelastic_100_asperity_field",),
    ),
    Fault(
        "gmres_no_long_restart",
        "fast solver: a stalled GMRES(30) is not continued with a long restart",
        "bem/solver/active_set.py",
        (("GMRES_LONG_RESTART = 200\n", "GMRES_LONG_RESTART = 30\n"),),
        ("tests/bem/test_asperity_systems.py::test_three_merging_contacts_at_c1000_converge",
         "tests/bem/test_asperity_systems.py::"
         "test_long_restart_converges_the_non_normal_c1000_system_in_fewer_iterations"),
    ),
    Fault(
        "growth_after_convergence_only",
        "active-set iteration: a region the iterate reaches is grown only after converging on it",
        "bem/solver/active_set.py",
        (("        grow = sides if any(any(sd) for sd in sides) else None\n", "        grow = None\n"),),
        ("tests/bem/test_asperity_systems.py::"
         "test_region_too_small_grows_within_the_iteration_same_answer_few_extra_solves",),
    ),
    Fault(
        "mean_field_off",
        "plan: the expected contacts independent (no point-load coupling between asperities)",
        "bem/plan/regions.py",
        (("MEAN_FIELD_MAX = 2000\n", "MEAN_FIELD_MAX = 1\n"),),
        ("tests/bem/test_asperity_systems.py::test_expected_contacts_include_the_field_s_collective_settlement",),
    ),
    Fault(
        "region_margin_off",
        "plan: regions only REGION_HALF_WIDTH expected radii wide (no margin of cells for small contacts)",
        "bem/plan/regions.py",
        (("REGION_MARGIN_CELLS = 2.0\n", "REGION_MARGIN_CELLS = 0.0\n"),),
        ("tests/bem/test_asperity_systems.py::test_expected_contacts_include_the_field_s_collective_settlement",),
    ),
    Fault(
        "hertz_start_ignores_recess",
        "initial active set: heights counted from the tallest apex (f < D/2), not each asperity's own",
        "bem/solver/active_set.py",
        (("        masks = [fi - di < 0.5 * li for fi, di, li in zip(f, recess, local, strict=True)]\n",
          "        masks = [fi < 0.5 * li for fi, li in zip(f, local, strict=True)]\n"),),
        ("tests/bem/test_asperity_systems.py::"
         "test_initial_active_set_is_each_asperitys_hertz_contact_from_its_own_apex",),
    ),
    Fault(
        "joined_pair_shifted",
        "merged-contact study: the second sphere 6e-4 (h/5 of the finest quick grid) off its mirror place",
        "validation/merged.py",
        (("    centres[:, axis] = [-s, s]\n", "    centres[:, axis] = [-s, s + 6e-4]\n"),
         ("    if not math.isclose(sol.h, s / k, rel_tol=1e-12):\n", "    if False:\n")),
        ("tests/bem/test_asperity_systems.py::"
         "test_joined_contacts_open_along_the_ridge_and_converge_at_the_predicted_orders",),
    ),
    Fault(
        "precompile_misses_a_kernel",
        "cold-start child: its wear input ends before the first failure (the front kernel is not compiled)",
        "elastowear/runtime/precompile.py",
        (("WearParameters(path=10.0)", "WearParameters(path=1.0)"),),
        ("tests/app/test_precompile.py::test_child_fills_an_empty_cache_stage_by_stage",
         "tests/app/test_precompile.py::test_cold_run_compiles_no_waited_kernel_and_gives_the_same_result"),
    ),
    Fault(
        "precompile_not_waited_for",
        "cold-start child started but the stress stage does not wait for it (compiles its kernels itself)",
        "elastowear/pipeline.py",
        (("        pre.wait(\"stress_profile\")\n", ""),),
        ("tests/app/test_precompile.py::test_cold_run_compiles_no_waited_kernel_and_gives_the_same_result",),
    ),
)


def copy_repo(dst: Path) -> None:
    """Tracked and untracked-but-not-ignored files, plus the __pycache__ directories beside them (numba
    caches), with their modification times."""
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True,
                         capture_output=True).stdout.decode()
    dirs = set()
    for rel in filter(None, out.split("\0")):
        src = ROOT / rel
        if not src.is_file():
            continue
        (dst / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst / rel)
        dirs.add(src.parent)
    for d in dirs:
        cache = d / "__pycache__"
        if cache.is_dir():
            shutil.copytree(cache, dst / cache.relative_to(ROOT), dirs_exist_ok=True)


def run_tests(root: Path, tests: tuple[str, ...]) -> tuple[int, list[str], float]:
    """pytest on ``tests`` inside the copy ``root`` (imports from the copy first): exit status, the failed
    test names, seconds."""
    xml = root / ".faults-junit.xml"
    xml.unlink(missing_ok=True)
    env = dict(os.environ, PYTHONPATH=str(root), PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={xml}", *tests]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    failed = []
    if xml.exists():
        for tc in ET.parse(xml).getroot().iter("testcase"):
            if any(c.tag in ("failure", "error") for c in tc):
                failed.append(tc.get("name", "?"))
    if proc.returncode not in (0, 1):  # collection error, usage error, ...
        failed.append(f"pytest exit {proc.returncode}: {proc.stdout[-300:]}{proc.stderr[-300:]}")
    return proc.returncode, failed, seconds


def apply(root: Path, fault: Fault) -> tuple[bytes, os.stat_result] | str:
    """Apply ``fault`` in the copy; returns the original bytes and stat for restoring, or why it does not
    apply."""
    path = root / fault.path
    original, st = path.read_bytes(), path.stat()
    text = original.decode()
    for old, new in fault.edits:
        n = text.count(old)
        if n != 1:
            return f"does not apply: {n} matches of {old.strip()[:60]!r}"
        text = text.replace(old, new)
    path.write_text(text)
    return original, st


def restore(root: Path, fault: Fault, saved: tuple[bytes, os.stat_result]) -> None:
    path = root / fault.path
    path.write_bytes(saved[0])
    os.utime(path, ns=(saved[1].st_atime_ns, saved[1].st_mtime_ns))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", metavar="KEY", help="run only these faults")
    ap.add_argument("--list", action="store_true", help="list the faults and exit")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    args = ap.parse_args(argv)
    faults = [f for f in FAULTS if not args.only or f.key in args.only]
    if args.only and len(faults) != len(set(args.only)):
        known = {f.key for f in FAULTS}
        ap.error(f"unknown fault(s) {sorted(set(args.only) - known)}; known: {sorted(known)}")
    if args.list:
        for f in faults:
            print(f"{f.key}: {f.what}\n    {f.path}; tests: {' '.join(f.tests)}")
        return 0
    ok = True
    rows = []
    with tempfile.TemporaryDirectory(prefix="elastowear-faults-") as tmp:
        root = Path(tmp)
        copy_repo(root)
        if not args.no_baseline:
            tests = tuple(dict.fromkeys(t for f in faults for t in f.tests))
            rc, failed, sec = run_tests(root, tests)
            print(f"baseline (no fault): {'pass' if rc == 0 else 'FAIL ' + ', '.join(failed)} ({sec:.0f} s)")
            if rc != 0:
                print("the unmutated copy must pass first; stopping")
                return 1
        for f in faults:
            saved = apply(root, f)
            if isinstance(saved, str):
                rows.append((f, "NOT APPLIED", saved, 0.0))
                ok = False
                continue
            try:
                rc, failed, sec = run_tests(root, f.tests)
            finally:
                restore(root, f, saved)
            # only failing tests count: a fault that breaks collection (syntax, import) is a broken fault
            caught = rc == 1 and bool(failed)
            result = "caught" if caught else ("BROKEN FAULT" if rc not in (0, 1) else "NOT CAUGHT")
            ok &= caught
            rows.append((f, result, ", ".join(failed) or "-", sec))
            print(f"  {f.key}: {result} ({sec:.0f} s)", flush=True)
    w = max(len(f.key) for f, *_ in rows) if rows else 10
    print()
    print(f"| {'fault':<{w}} | result | s | failing tests | what |")
    print(f"|{'-' * (w + 2)}|---|---|---|---|")
    for f, result, detail, sec in rows:
        print(f"| {f.key:<{w}} | {result} | {sec:.0f} | {detail} | {f.what} ({f.path}) |")
    print(f"\n{sum(r[1] == 'caught' for r in rows)} of {len(rows)} faults make the suite fail.")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
