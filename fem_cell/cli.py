"""The ``fem-cell`` command.

::

    fem-cell check SCENE [--set key=value ...]        validate and print the resolved scene
    fem-cell run SCENE [--method fe|fd] [--out DIR] [--set key=value ...] [--resume DIR]
    fem-cell traveling [SCENE] [--mode paper|fixed-point] [--stability] [--out DIR]
    fem-cell traveling [SCENE] --continue KEY=A:B [--points N | --step DS] [--stability] --out DIR
    fem-cell study NAME SCENE [--quick] [--out DIR]
    fem-cell view DIR [--no-gif] [--fps N]            draw DIR/cell.png and DIR/crawl.gif (pyvista)
    fem-cell sweep SWEEP.toml --out DIR [--engine local|mpi] [--workers N]
    fem-cell warmup [--list] [--if-needed]            compile and cache every kernel of the default runs

Exit codes: 0 success, 2 bad input (scene, options, a damaged checkpoint,
started under ``mpirun -n N``), 3 a run stopped (blow-up, Newton failure,
cell left the grid, SIGTERM or SIGINT; outputs and checkpoint kept), 1
anything else.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Callable, Sequence

from . import __version__
from .errors import FemCellError, SceneError
from .methods import METHODS, solver_module

__all__ = ["main", "build_parser"]

log = logging.getLogger("fem_cell")

#: Commands that are one serial process each (refused under ``mpirun -n N``, N > 1: never N copies in one folder).
SERIAL_COMMANDS = ("run", "traveling", "study")

def _scene(args: argparse.Namespace, extra: list[str] | None = None):
    from .scene import load_scene, validate_for

    overrides = list(args.set or []) + (extra or [])
    scene = load_scene(args.scene, overrides)
    command = args.command if args.command != "check" else None
    if command in ("run", "traveling", "study"):
        if command == "run" and getattr(args, "method", None):
            scene = scene.with_changes(**{"method.name": args.method})
        validate_for(scene, command, study=getattr(args, "name", None))
    return scene


def cmd_check(args: argparse.Namespace) -> int:
    from .scene import to_toml

    scene = _scene(args)
    sys.stdout.write(to_toml(scene))
    nx, ny = scene.grid_shape()
    print(f"# ok: {scene.source}: {scene['shape.kind']} with {len(scene.polygon)} boundary points, "
          f"grid {nx - 1} x {ny - 1} cells (h = {scene.h:.6g}), T = {scene.T:.6g}, method {scene.method}")
    return 0


def _num(v, fmt: str = ".6g") -> str:
    return "n/a" if v is None else format(v, fmt)


def cmd_run(args: argparse.Namespace) -> int:
    from .io import find_checkpoint
    from .timeloop import run

    scene = _scene(args)
    out = Path(args.out or args.resume or scene["output.dir"])
    ck = None
    if args.resume:
        ck, data = find_checkpoint(out)
    mod = solver_module(scene.method)
    if args.resume:
        if not hasattr(mod, "load_stepper"):
            raise SceneError(f"--resume: the {scene.method} solver cannot resume from a checkpoint")
        t_ck = float(data["t"])
        if t_ck >= scene.T * (1 - 1e-9):
            print(f"fem-cell run: the run in {out}/ is complete (t = {t_ck:.6g}, time.T = {scene.T:.6g}); to carry "
                  f"it on, give a later end time, e.g. --set time.T={2 * t_ck:.6g}")
            return 0
        stepper = mod.load_stepper(scene, ck)
    else:
        stepper = mod.make_stepper(scene)
    print(f"fem-cell run: {scene.source}, method {scene.method}, T = {scene.T:.6g} -> {out}/"
          + (f" (resumed at t = {stepper.t:.6g})" if args.resume else ""))
    summary = run(scene, stepper, out, resume=bool(args.resume), checkpoint=ck)
    w = summary["velocity_window"]
    print(f"done: t = {_num(summary['t'])}, area = {_num(summary['area'])}, perimeter = {_num(summary['perimeter'])}, "
          f"vx = {_num(summary['vx'])}, vy = {_num(summary['vy'], '.3g')} (slope over t in [{_num(w['t0'], '.4g')}, "
          f"{_num(w['t1'], '.4g')}]) ({summary['steps']} steps, {summary['wall_time_s']:.1f} s)")
    stages = summary.get("stage_times_s") or {}
    total = sum(stages.values())
    if total > 0:
        print("time per stage:  " + "  ".join(f"{k} {v:.2f} s ({100 * v / total:.0f}%)"
                                             for k, v in sorted(stages.items(), key=lambda kv: -kv[1]) if v > 0))
    print(f"outputs: {out}/diagnostics.csv, {out}/summary.json, {out}/fields/ (open {out}/*.pvd in ParaView)"
          + (f", plot {summary['png']}" if summary.get("png") else ""))
    if scene["output.view"]:
        _view_step(out)
    return 0


def _view_step(out: Path) -> None:
    """``output.view``: the pictures of ``fem-cell view``; a run that cannot draw them still succeeded."""
    from .view import render_run

    try:
        files = render_run(out)
    except FemCellError as exc:
        print(f"fem-cell: warning: output.view: {exc}", file=sys.stderr)
        return
    print("view: " + ", ".join(str(f) for f in files.values()))


def cmd_view(args: argparse.Namespace) -> int:
    from .view import render_run

    out = Path(args.dir)
    if not out.is_dir():
        raise SceneError(f"fem-cell view {out}: no such folder (give the --out folder of a `fem-cell run`)")
    if not args.fps > 0:
        raise SceneError(f"fem-cell view --fps {args.fps:g}: must be a number > 0")
    files = render_run(out, gif=not args.no_gif, fps=args.fps)
    print("view: " + ", ".join(str(f) for f in files.values()))
    return 0


def cmd_traveling(args: argparse.Namespace) -> int:
    scene = _scene(args)  # bad input first: one line, before the FE stack is loaded
    from .traveling import run_traveling

    if args.continue_range:
        return _traveling_branch(args, scene)
    if args.points is not None or args.step is not None:
        raise SceneError("--points and --step go with --continue KEY=A:B")
    if args.stability and args.mode == "paper":
        raise SceneError("--stability linearises about the fixed point of T; it cannot be combined with --mode paper")
    if args.stability:
        from .traveling.stability import check_edges

        check_edges(args.stability_edges)
    out = Path(args.out or "out_traveling")
    res = run_traveling(scene, mode=args.mode, out_dir=out)
    print(f"traveling domain ({args.mode}): s0 = {res.s0:.6g}, k = {res.k:.6g}, area = {res.area:.6g} -> {out}/")
    if args.stability:
        from .traveling.run import run_stability

        sp = run_stability(res, args.stability_edges, out)
        print(sp.table())
        print("translations (neutral): " + ", ".join(f"{m.label} {m.eigenvalue.real:.3g}" for m in sp.translations)
              + f"; {'stable' if sp.stable else 'UNSTABLE'} -> {out}/stability.csv, {out}/spectrum.png")
    return 0


def _traveling_branch(args: argparse.Namespace, scene) -> int:
    from .traveling.run import run_continuation

    if args.mode == "paper":
        raise SceneError("--continue follows the fixed point of T; it cannot be combined with --mode paper")
    out = Path(args.out or "out_branch")
    br = run_continuation(scene, args.continue_range, points=args.points, step=args.step, out_dir=out,
                          stability_edges=args.stability_edges if args.stability else None)
    last = br.points[-1]
    print(f"branch in {br.key}: {len(br.points)} points, {br.key} = {br.points[0].value:.6g} .. {last.value:.6g}, "
          f"last s0 = {last.s0:.6g}, k = {last.k:.6g}, area = {last.area:.6g} -> {out}/branch.csv, {out}/branch.png")
    if br.reason:
        print(br.reason)
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    from .studies import STUDIES as names

    if args.name not in names:
        raise SceneError(f"fem-cell study: unknown study {args.name!r}; available: {', '.join(names) or 'none'}")
    scene = _scene(args)
    out = Path(args.out or f"out_study_{args.name}")
    extra = {}
    if args.reference is not None:
        if args.name != "work-precision":
            raise SceneError(f"fem-cell study {args.name}: --reference applies to work-precision only")
        extra["reference"] = args.reference
    names[args.name](scene, out_dir=out, quick=args.quick, **extra)
    print(f"study {args.name}: outputs in {out}/")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    import signal

    from .sweep import run_sweep
    from .sweep.driver import RankError

    # a batch system's stop (SIGTERM) ends a sweep like Ctrl-C: the running points save their state
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        report = run_sweep(args.sweep, args.out, engine=args.engine, workers=args.workers)
    except RankError as exc:  # under MPI, rank 0 alone prints the error
        return exc.exit_code
    return 0 if report is None or report.all_ok else 3


def cmd_warmup(args: argparse.Namespace) -> int:
    from .warmup import needed, warmup

    if args.if_needed:
        why = needed()
        if why is None:
            from . import _runtime

            print(f"fem-cell warmup: the kernels and forms in {_runtime.cache_root()} are up to date")
            return 0
        print(f"fem-cell warmup: {why}")
    if args.jobs is not None and args.jobs not in (1, 2):
        raise SceneError(f"fem-cell warmup --jobs {args.jobs}: must be 1 or 2")
    warmup(verbose=args.list, jobs=args.jobs)
    return 0


def _add_scene_args(p: argparse.ArgumentParser, optional: bool = False) -> None:
    if optional:
        p.add_argument("scene", nargs="?", default=None, help="scene TOML file (default: the paper's settings)")
    else:
        p.add_argument("scene", help="scene TOML file, e.g. demos/scenes/circle.toml")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scene key without editing the file, e.g. --set grid.h=0.05 (repeatable)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fem-cell`` (every subcommand has ``--help``)."""
    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = argparse.ArgumentParser(prog="fem-cell", description=__doc__.split("\n\n")[0], formatter_class=fmt)
    p.add_argument("--version", action="version", version=f"fem_cell {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress of the solvers")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    c = sub.add_parser("check", help="validate a scene and print it resolved", formatter_class=fmt)
    _add_scene_args(c)
    c.set_defaults(func=cmd_check)

    r = sub.add_parser("run", help="run a scene (time-dependent moving boundary problem)", formatter_class=fmt)
    _add_scene_args(r)
    r.add_argument("--method", choices=sorted(METHODS), help="override method.name")
    r.add_argument("--out", help="output folder (default: the scene's output.dir)")
    r.add_argument("--resume", metavar="DIR", help="continue a stopped run from DIR/checkpoint.npz")
    r.set_defaults(func=cmd_run)

    t = sub.add_parser("traveling", help="compute the traveling domain (paper section 4)", formatter_class=fmt)
    _add_scene_args(t, optional=True)
    t.add_argument("--mode", choices=["paper", "fixed-point"], default="fixed-point",
                   help="'paper': the published procedure (shift (4.4)); 'fixed-point': the true fixed point of T")
    t.add_argument("--out", help="output folder", default=None)
    t.add_argument("--continue", dest="continue_range", metavar="KEY=A:B", default=None,
                   help="follow the fixed point in a model parameter (beta, Vd, C2, b0, gamma) from A to B")
    tn = t.add_mutually_exclusive_group()
    tn.add_argument("--points", type=int, default=None, help="with --continue: equally spaced points (default 20)")
    tn.add_argument("--step", type=float, default=None, help="with --continue: the parameter step")
    t.add_argument("--stability", action="store_true",
                   help="leading eigenvalues of the time-dependent problem linearised about the traveling domain "
                        "(with --continue: at every point)")
    t.add_argument("--stability-edges", type=int, default=100, metavar="M",
                   help="boundary vertices of the linearised problem's mesh (triangle size = perimeter / M)")
    t.set_defaults(func=cmd_traveling)

    s = sub.add_parser("study", help="convergence, work-precision and stability studies", formatter_class=fmt)
    s.add_argument("name", help="study name (convergence, work-precision, stability, ...)")
    _add_scene_args(s)
    s.add_argument("--quick", action="store_true", help="a small, fast version (used by the tests)")
    s.add_argument("--out", help="output folder", default=None)
    s.add_argument("--reference", choices=["traveling", "extrapolated"], default=None,
                   help="work-precision: measure the settled state against the traveling domain (default) or "
                        "the short-time state against the extrapolated FE P2 family")
    s.set_defaults(func=cmd_study)

    v = sub.add_parser("view", help="draw a run with pyvista: DIR/cell.png (last output) and DIR/crawl.gif",
                       formatter_class=fmt)
    v.add_argument("dir", metavar="DIR", help="the --out folder of a `fem-cell run` (with output.fields = true)")
    v.add_argument("--no-gif", action="store_true", help="only cell.png")
    v.add_argument("--fps", type=float, default=4.0, help="frames per second of crawl.gif")
    v.set_defaults(func=cmd_view)

    w = sub.add_parser("sweep", help="a family of runs (or traveling domains) over scene keys, in parallel",
                       formatter_class=fmt, description="Run every point of SWEEP.toml (base scene, [set], "
                       "[axes]) as its own process; rows in DIR/results.csv as points finish; rerunning skips "
                       "finished points and resumes stopped ones. Exit 3 when a point did not finish ok.")
    w.add_argument("sweep", metavar="SWEEP.toml", help="sweep TOML file (see docs/sweeps.md)")
    w.add_argument("--out", required=True, metavar="DIR", help="output folder (DIR/runs/<point>/, DIR/results.csv, DIR/*.png)")
    w.add_argument("--engine", choices=["local", "mpi"], default="local",
                   help="'local': processes on this host; 'mpi': the ranks of mpirun/srun (rank 0 writes)")
    w.add_argument("--workers", type=int, default=None, metavar="N",
                   help="points at once: on this host (local; default: the cores) or per rank (mpi; default 1)")
    w.set_defaults(func=cmd_sweep)

    u = sub.add_parser("warmup", help="compile and cache the numba kernels and FE forms of the default runs",
                       formatter_class=fmt, description="Run a few coarse steps of each default path (FD, FE "
                       "moving and remeshed, the traveling domain) so that every kernel and form they use is "
                       "compiled into the cache folder; the first real run then compiles nothing. "
                       "`make demo` and `make test` run it once after the install.")
    u.add_argument("--list", action="store_true", help="list each kernel compiled, with its compile time")
    u.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="1: one process; 2: FD and FE in two processes at once (default: 2 on 2 cores or more)")
    u.add_argument("--if-needed", action="store_true",
                   help="only when the caches are older than the package or from another numba/FFCx version")
    u.set_defaults(func=cmd_warmup)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 bad input, 3 run stopped, 1 other)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        if args.command in SERIAL_COMMANDS:
            from .parallel import refuse_parallel

            refuse_parallel(args.command)
        return func(args)
    except FemCellError as exc:
        if str(exc):  # under mpirun only rank 0 says why
            print(f"fem-cell: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] not in ("dolfinx", "gmsh", "pyvista"):
            raise
        print(f"fem-cell: error: fem-cell {args.command} needs {exc.name.split('.')[0]}, which is not installed "
              "(bash .ci/setup.sh installs it; without DOLFINx, `fem-cell run --method fd` works)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fem-cell: interrupted; outputs written so far are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
