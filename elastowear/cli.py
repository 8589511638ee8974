"""The ``elastowear`` command line (also ``python -m elastowear``).

Exit status: 0 success, 2 bad input (invalid scene or option, a scene beyond the resource limits, an
output path that cannot be used, existing output without ``--force``), 1 numerical failure (solver did
not converge, non-finite result) or an internal error, 128 + the signal number when a signal ends the run
(130 Ctrl-C, 143 SIGTERM, 129 SIGHUP, 131 SIGQUIT; nothing partial is left behind).
Every failure is reported as one line per problem on stderr (``elastowear: ...``); ``--debug`` anywhere on
the command line (or ``ELASTOWEAR_DEBUG=1``) also prints the traceback.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import signal
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from elastowear.options import OptionParser

if TYPE_CHECKING:
    from elastowear.scene import Scene

# This module imports only the standard library at first: ``elastowear sweep`` starts its worker
# processes' fork server before anything heavy is imported (:func:`elastowear.sweep.start.prestart`); the
# commands import the rest (numpy, the scene's pydantic models) when they run.

#: Subcommands implemented elsewhere: name -> (module, function, one-line help). Called as ``fn(argv)``.
DISPATCH: dict[str, tuple[str, str, str]] = {
    "validate": ("validation.report", "main",
                 "validation report: BEM vs Hertz vs FEM vs limits (--quick, --stress-test, --out DIR)"),
    "bench": ("validation.bench", "main", "run time against error tables (--out DIR)"),
    "summits": ("elastowear.summits", "main", "the asperity scene of a height map's summits: summits SCAN"),
    "sweep": ("elastowear.sweep.run", "main",
              "parameter studies on Dask: sweep SWEEP.toml [--scheduler ADDR] [--out DIR]"),
}


#: ``elastowear fem --cells-per-radius`` range: at least 2 (fem_check's own minimum); at most 128
#: (measured: N = 48 gives 36 098 dofs and 0.30 GB peak, N = 96 114 370 dofs and 0.96 GB, memory ~ N^1.7,
#: so about 1.6 GB and several minutes at 128).
FEM_CELLS_PER_RADIUS = (2, 128)


class Terminated(KeyboardInterrupt):
    """SIGTERM, SIGHUP or SIGQUIT (batch schedulers, a closed terminal, Ctrl-\\): unwinds like Ctrl-C, so no
    partial output is left; the exit status is 128 + ``signum``."""

    def __init__(self, signum: int = signal.SIGTERM) -> None:
        super().__init__(signum)
        self.signum = int(signum)


#: Signals that end a run by unwinding (:class:`Terminated`; SIGINT is Python's KeyboardInterrupt).
ENDING_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP", "SIGQUIT")
                       if hasattr(signal, name))


def _err(msg: str) -> None:
    print(f"elastowear: {msg}", file=sys.stderr)


def _lines(prefix: str, exc: BaseException) -> None:
    """One stderr line per line of the exception's message."""
    text = str(exc) or type(exc).__name__
    for line in text.splitlines() or [text]:
        _err(f"{prefix}{line}")


def resolve_scene(source: str | None, overrides: Sequence[str], default: str | None = None
                  ) -> tuple[Scene, str]:
    """The scene named on the command line and a short name for it (file stem or preset name).

    ``source``: a TOML file, a built-in preset name, or ``None`` for the preset ``default`` (default: the
    default preset, :data:`elastowear.catalog.DEFAULT`); resolved as the Python API's
    :func:`elastowear.load_scene` resolves it.
    """
    from elastowear import catalog
    from elastowear.api import resolve

    return resolve(source, list(overrides), catalog.DEFAULT if default is None else default)


# -- commands -------------------------------------------------------------------------------------------
def _out_option(value: str | None) -> None:
    """Refuse an empty ``--out`` (it would silently mean the default directory)."""
    if value is not None and not value.strip():
        from elastowear.errors import OutputError

        raise OutputError(f"--out = {value!r}: an empty path; allowed: a directory path (omit --out for "
                          "runs/<scene name>)")


def cmd_run(args: argparse.Namespace) -> int:
    """``run``: one scene into ``--out``."""
    from elastowear.runtime import precompile

    _out_option(args.out)

    # started before the scene is read (the import of the scene model takes most of a second), so offered
    # every stage it prepares: a stage the scene does not ask for costs the other core a little work
    with precompile.Precompiler(precompile.offered_stages(precompile.CHILD_ORDER)) as pre:
        from elastowear.pipeline import run_scene

        scene, name = resolve_scene(args.scene, args.set)
        out = Path(args.out) if args.out is not None else Path("runs") / name
        summary = run_scene(scene, out, force=args.force, progress=not args.no_progress, precompile=pre)
    c, s, w = summary["contact"], summary["stress"], summary["wear"]
    print(f"wrote {out}/ ({', '.join(summary['files'])})")
    if c is not None:
        print(f"  contact: approach {c['approach']:.6g}, max pressure {c['max_pressure']:.6g}, "
              f"friction coefficient {c['friction_coefficient']:.6g}")
    if s is not None:
        print(f"  stress: max sigma_p/E_long {s['max_reduced_stress_over_E_long']:.6g} at depth "
              f"{s['depth_of_max']:.6g}")
    if w is not None and w.get("incubation_path") is not None:
        print(f"  wear: incubation path S'* {w['incubation_path']:.6g}")
    print(f"  total time {summary['timing']['total']:.2f} s")
    return 0


def cmd_presets(args: argparse.Namespace) -> int:
    """``presets``: names and titles."""
    from elastowear import catalog as presets

    names = presets.names()
    width = max(len(n) for n in names)
    for n in names:
        mark = " (default)" if n == presets.DEFAULT else ""
        print(f"{n:<{width}}  {presets.title(n)}{mark}")
    return 0


def cmd_show_preset(args: argparse.Namespace) -> int:
    """``show-preset NAME``: the resolved preset as TOML."""
    from elastowear import catalog as presets

    scene = presets.load(args.name)
    header = (f"elastowear preset {args.name!r} (all defaults filled in; stress.depth/points absent = "
              f"automatic)\nrun it: elastowear run {args.name}   or save this text and run the file")
    sys.stdout.write(presets.to_toml(scene, header))
    return 0


def cmd_fem(args: argparse.Namespace) -> int:
    """``fem``: the scikit-fem reference for a scene's single elastic asperity (on a layer when the scene's
    material has a thickness)."""
    from elastowear.output.files import NumericalError, RunDirectory
    from elastowear.scene import SceneError

    _out_option(args.out)
    # the FEM needs only material, asperity and load: the BEM stress/wear stages' limits do not apply
    scene, name = resolve_scene(args.scene, [*args.set, "output.want=[]"], default="single")
    mat = scene.material.build()
    if scene.asperities.n != 1 or not mat.is_elastic:
        raise SceneError(f"fem: the scene has {scene.asperities.n} asperities and c_eff = {mat.c_eff:g}; "
                         "allowed: exactly one elastic asperity (asperities.count = 1, no creep / c = 1)")
    out = Path(args.out) if args.out is not None else Path("runs") / f"{name}-fem"
    import fem_check

    lo, hi = FEM_CELLS_PER_RADIUS
    if args.cells_per_radius is not None and not lo <= args.cells_per_radius <= hi:
        raise SceneError(f"--cells-per-radius = {args.cells_per_radius}: allowed: an integer in [{lo}, {hi}] "
                         f"(FE elements per Hertz contact radius; memory and time grow about as its square)")
    kwargs: dict[str, Any] = {}
    if args.cells_per_radius is not None:
        kwargs["cells_per_radius"] = args.cells_per_radius
    if mat.thickness is not None:  # a layer on a rigid base (material.thickness, material.base)
        kwargs.update(thickness=mat.thickness, base=mat.base)
    with RunDirectory(out, args.force) as rd:
        try:
            result = fem_check.solve_indentation(mat.E, mat.nu, scene.asperities.radius, scene.sliding.load,
                                                 **kwargs)
        except fem_check.ContactNotConverged as exc:
            raise NumericalError(f"FEM contact: {exc}") from exc
        fem_check.write_outputs(result, rd.path)
        rd.commit()
    print(f"wrote {out}/ (max pressure {result.max_pressure:.6g}, contact radius "
          f"{result.contact_radius:.6g}, approach {result.approach:.6g}, dofs {result.dofs})")
    return 0


def _dispatch(name: str, argv: list[str]) -> int:
    module, func, _ = DISPATCH[name]
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name == module or module.startswith(f"{exc.name}."):
            _err(f"{name}: not available in this installation (module {module} not found)")
            return 1
        raise
    rc = getattr(mod, func)(argv)
    return 0 if rc is None else int(rc)


# -- parser ---------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The argparse parser (``validate``/``bench``/``sweep`` are listed; their options belong to them)."""
    from elastowear import catalog as presets

    p = OptionParser(prog="elastowear", description="Fatigue wear of elastomers in sliding "
                                "contact: viscoelastic BEM, subsurface stress, damage kinetics.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def scene_args(sp: argparse.ArgumentParser, what: str) -> None:
        sp.add_argument("scene", nargs="?", metavar="SCENE",
                        help=f"scene TOML file or built-in preset name (default: {what})")
        sp.add_argument("--out", metavar="DIR", help="output directory (default: runs/<scene name>)")
        sp.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override a scene key; VALUE is a TOML literal (else a string); repeatable")
        sp.add_argument("--force", action="store_true", help="replace a non-empty output directory")

    run = sub.add_parser("run", help="run one scene (contact, stress, wear, VTK, plots)")
    scene_args(run, f"the preset {presets.DEFAULT!r}, the paper's Fig. 2 case")
    run.add_argument("--no-progress", action="store_true", help="no progress bars")
    run.set_defaults(func=cmd_run)

    sub.add_parser("presets", help="list the built-in scenes").set_defaults(func=cmd_presets)
    sp = sub.add_parser("show-preset", help="print a built-in scene as TOML")
    sp.add_argument("name", metavar="NAME")
    sp.set_defaults(func=cmd_show_preset)

    fem = sub.add_parser("fem", help="scikit-fem reference for a single elastic asperity")
    scene_args(fem, "the preset 'single'")
    fem.add_argument("--cells-per-radius", type=int, metavar="N",
                     help="FE mesh size a_Hertz/N near the contact (default: the FEM's own)")
    fem.set_defaults(func=cmd_fem)

    for name, (_, _, text) in DISPATCH.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


#: The ending signals this process received (an exception they cause inside a C extension, e.g. a module's
#: initialisation interrupted, reaches the command line as another error: it is reported as the signal).
_RECEIVED: list[int] = []


def _on_signal(signum: int, frame: object) -> None:
    _RECEIVED.append(signum)
    raise Terminated(signum)


def _on_interrupt(signum: int, frame: object) -> None:
    _RECEIVED.append(signum)
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv or os.environ.get("ELASTOWEAR_DEBUG", "") not in ("", "0")
    argv = [a for a in argv if a != "--debug"]
    previous: dict[int, object] = {}
    _RECEIVED.clear()
    try:
        for sig in ENDING_SIGNALS:
            previous[sig] = signal.signal(sig, _on_signal)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # Python's Ctrl-C, not ignored
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, _on_interrupt)
    except ValueError:  # not the main thread: leave signals alone
        pass
    try:
        return _main(argv, debug)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)  # type: ignore[arg-type]


def console() -> None:
    """The ``elastowear`` command (console script and ``python -m elastowear``): :func:`main`, then exit.

    Once the work is done its status stands: a Ctrl-C or SIGTERM that arrives while the interpreter shuts
    down (thread pools, Dask) exits at once with that status instead of a signal death. Every object left is
    then moved to the collector's permanent generation (:func:`gc.freeze`): the interpreter's exit skips
    collecting them (every output is closed by then; measured: the exit after ``elastowear run`` of the
    default scene 0.6-1.0 s -> 0.06 s, after a sweep 0.3 s -> 0.05 s)."""
    code = main()

    def _finished(signum: int, frame: object) -> None:
        os._exit(code)

    signal.signal(signal.SIGINT, _finished)
    for sig in ENDING_SIGNALS:
        signal.signal(sig, _finished)
    gc.freeze()
    sys.exit(code)


def _main(argv: list[str], debug: bool) -> int:
    def trace() -> None:
        if debug:
            traceback.print_exc(file=sys.stderr)

    if argv and argv[0] == "sweep":
        from elastowear.sweep.start import prestart

        prestart(argv[1:])  # the fork server's imports and warm-up overlap this process's imports
    import numpy as np

    from elastowear.output.files import NumericalError
    from elastowear.scene import SceneError

    try:
        if argv and argv[0] in DISPATCH:
            return _dispatch(argv[0], argv[1:])
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:
            return 0 if exc.code in (0, None) else 2
        if args.command is None:
            parser.print_help(sys.stderr)
            return 2
        return args.func(args)
    except Terminated as exc:
        trace()
        _err(f"terminated by {signal.Signals(exc.signum).name} (no output directory was completed)")
        return 128 + exc.signum
    except KeyboardInterrupt:
        trace()
        _err("interrupted (no output directory was completed)")
        return 130
    except BrokenPipeError:
        # stdout closed early (e.g. `elastowear presets | head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except SceneError as exc:
        trace()
        _lines("bad input: ", exc)
        return 2
    except NumericalError as exc:
        trace()
        _lines("numerical failure: ", exc)
        return 1
    except (ArithmeticError, np.linalg.LinAlgError) as exc:
        trace()
        _err(f"numerical failure: {type(exc).__name__}: {exc}")
        return 1
    except MemoryError as exc:
        trace()
        _err(f"out of memory ({exc or 'MemoryError'}): the scene needs more memory than this machine has; "
             "lower mesh.cells or drop stages from output.want (rerun with --debug for the traceback)")
        return 1
    except OSError as exc:
        trace()
        where = f" ({exc.filename})" if exc.filename else ""
        _err(f"operating-system error: {exc.strerror or exc}{where}")
        return 2
    except Exception as exc:  # the last resort: one line, never a bare traceback
        trace()
        if _RECEIVED:  # the error a signal caused where it landed: the signal ended the run
            _err(f"terminated by {signal.Signals(_RECEIVED[0]).name} (no output directory was completed)")
            return 128 + _RECEIVED[0]
        text = " ".join(str(exc).split())
        _err(f"internal error: {type(exc).__name__}: {text} (rerun with --debug for the traceback)")
        return 1
