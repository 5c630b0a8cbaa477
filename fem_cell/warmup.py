"""``fem-cell warmup``: compile and cache every kernel the default runs need, before the first run needs it.

The level-set, FD and FE kernels are numba functions cached on disk
(``cache=True``, in ``NUMBA_CACHE_DIR``: see :mod:`fem_cell._runtime`), and the
FE forms are C modules that FFCx builds into the JIT cache folder. Both are
compiled for the argument types of their first call, so the warm-up calls them
the way a run does: it runs a few steps of each default path on a coarse grid,

1. FD: the circle at ``h = 0.1``, reinitialised every other step;
2. FE (P1, the moving mesh): the circle at ``h = 0.1``, reinitialised every other step;
3. FE with a new mesh every step (``mesh_motion = "remesh"``: the remeshing and the transfer of b);
4. the traveling domain (one fixed-point iteration on a coarse mesh: its forms);

and reports, per step, the kernels it compiled and the seconds that took. On
two cores or more, the FD step runs in a second process beside the others (the
two halves of the compile work; the kernels both use are compiled by both). Run
again, every step loads from the caches and compiles nothing (a few seconds in
all). The grids, meshes and end times of a user's run do not matter: a kernel
is compiled per argument type, a form per element and expression.

A warm-up leaves a stamp in the cache folder (:func:`stamp_path`: the numba and
FFCx versions); ``fem-cell warmup --if-needed`` (what the set-up scripts run)
does nothing while the stamp matches and no source file of the package is newer.
"""

from __future__ import annotations

import importlib.metadata
import json
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .compile_meter import CompileMeter

__all__ = ["STEPS", "WarmupStep", "warmup", "needed", "stamp_path"]

#: A coarse grid and a few steps: every stage of a step runs (the reinitialisation every other step).
_COARSE = ["grid.h=0.1", "output.plots=false", "output.fields=true"]


def _run(overrides: list[str], steps: int = 4) -> None:
    from .methods import make_stepper
    from .scene import load_scene, validate_for
    from .timeloop import run

    scene = validate_for(load_scene(None, _COARSE + overrides), "run")
    stepper = make_stepper(scene)
    dt = scene.dt or stepper.suggested_dt()
    scene = scene.with_changes(**{"time.T": steps * dt, "output.every": 2 * dt})
    with tempfile.TemporaryDirectory(prefix="fem_cell-warmup-") as out:
        run(scene, stepper, Path(out), progress=False)


def _fd() -> None:
    _run(["method.name=fd", "method.fd.reinit_every=2", "method.fd.velocity_lag=2"])


def _fe() -> None:
    _run(["method.name=fe", "method.fe.reinit_every=2", "method.fe.mesh_size=0.1"])


def _fe_remesh() -> None:
    _run(["method.name=fe", "method.fe.reinit_every=2", "method.fe.mesh_size=0.1", "method.fe.mesh_motion=remesh"],
         steps=2)


def _traveling() -> None:
    import logging

    from .traveling import run_traveling

    log = logging.getLogger("fem_cell.traveling")
    level = log.level
    log.setLevel(logging.ERROR)  # one iteration does not converge, and is not meant to
    try:
        run_traveling(None, mode="fixed-point", out_dir=None, progress=False, quick=True, iterations=1)
    finally:
        log.setLevel(level)


@dataclass(frozen=True)
class WarmupStep:
    """One step of the warm-up: what it runs and whether it needs DOLFINx."""

    label: str
    run: Callable[[], None]
    fenics: bool


STEPS: tuple[WarmupStep, ...] = (
    WarmupStep("FD: circle, 4 steps (h = 0.1)", _fd, False),
    WarmupStep("FE P1, moving mesh: circle, 4 steps", _fe, True),
    WarmupStep("FE P1, remeshed: circle, 2 steps", _fe_remesh, True),
    WarmupStep("traveling domain: 1 fixed-point iteration", _traveling, True),
)


def stamp_path() -> Path:
    """The warm-up's stamp in the cache folder (one per Python version: numba caches per Python)."""
    from . import _runtime

    return _runtime.cache_root() / f"warmup-py{sys.version_info.major}{sys.version_info.minor}.json"


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"package": str(Path(__file__).resolve().parent)}
    for dist in ("numba", "fenics-ffcx"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = None
    return out


def needed() -> str | None:
    """Why a warm-up is needed (``None``: the stamp matches and no source file is newer than it)."""
    from . import _runtime

    stamp = stamp_path()
    if not stamp.is_file():
        return f"no warm-up stamp in {stamp.parent}"
    try:
        old = json.loads(stamp.read_text())
    except (OSError, ValueError):
        return f"{stamp} is unreadable"
    if old != _versions():
        return "another numba, FFCx or package location than at the last warm-up"
    if not (_runtime.numba_cache_dir().is_dir() and _runtime.cache_dir().is_dir()):
        return "a cache folder was removed"
    t = stamp.stat().st_mtime
    newer = next((p for p in Path(__file__).resolve().parent.rglob("*.py") if p.stat().st_mtime > t), None)
    if newer is not None:
        return f"{newer.name} changed since the last warm-up"
    return None


def _run_steps(indices: list[int], verbose: bool, parallel: bool) -> dict:
    """Run the steps ``indices`` of :data:`STEPS` in this process, printing a line for each; their meter totals."""
    import importlib.util

    has_fenics = importlib.util.find_spec("dolfinx") is not None
    total: dict = {"numba_s": 0.0, "ffcx_s": 0.0, "ffcx_builds": 0, "compiled": 0, "own": 0}
    for i in indices:
        step = STEPS[i]
        head = f"  [{i + 1}/{len(STEPS)}] {step.label}"
        if step.fenics and not has_fenics:
            print(f"{head}: skipped (no DOLFINx)", flush=True)
            continue
        if not parallel:  # one process: the line is begun before the step and ended after it
            print(f"{head} ...", end="", flush=True)
        t0 = time.perf_counter()
        with CompileMeter() as meter:
            step.run()
        wall = time.perf_counter() - t0
        forms = f", {meter.ffcx_builds} forms built in {meter.ffcx_s:.1f} s" if meter.ffcx_builds else ""
        line = (f" {meter.own} kernels (+{meter.compiled - meter.own} of numba's library) compiled in "
                f"{meter.numba_s:.1f} s{forms} ({wall:.1f} s)")
        if verbose:
            line += "".join(f"\n        {sec:6.2f} s  {name}"
                            for name, sec in sorted(meter.kernels.items(), key=lambda kv: -kv[1]))
        print((f"{head} ..." if parallel else "") + line, flush=True)
        for key in ("numba_s", "ffcx_s", "ffcx_builds", "compiled", "own"):
            total[key] += getattr(meter, key)
    return total


#: The steps in two groups of about the same compile work (FD's kernels | FE's and the traveling domain's),
#: for two processes.
GROUPS = ([0], [1, 2, 3])


def default_jobs() -> int:
    """Processes of the warm-up: 2 when this process may use 2 cores or more, else 1."""
    import os

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return 2 if cores >= 2 else 1


def warmup(verbose: bool = False, jobs: int | None = None) -> dict:
    """Run :data:`STEPS`, printing one line per step (and, with ``verbose``, each kernel compiled).

    Parameters
    ----------
    verbose : bool
        Also list every kernel compiled, with its compile time.
    jobs : int, optional
        1: every step in this process; 2: the :data:`GROUPS` in two processes at once (kernels that both
        use are compiled by both, the later write kept). Default :func:`default_jobs`.

    Returns
    -------
    dict
        ``numba_s``, ``ffcx_s`` (compile seconds, summed over the processes), ``ffcx_builds``, ``compiled``
        (kernel signatures) and ``wall_s``.
    """
    from . import _runtime

    jobs = default_jobs() if jobs is None else jobs
    t_all = time.perf_counter()
    how = "in this process" if jobs == 1 else "in 2 processes (FD | FE and the traveling domain)"
    print(f"fem-cell warmup: compiling the kernels and forms of the default runs into {_runtime.cache_root()}, "
          f"{how}", flush=True)
    if jobs == 1:
        totals = [_run_steps(list(range(len(STEPS))), verbose, parallel=False)]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(len(GROUPS), mp_context=multiprocessing.get_context("spawn")) as pool:
            totals = list(pool.map(_run_steps, GROUPS, [verbose] * len(GROUPS), [True] * len(GROUPS)))
    total = {k: sum(t[k] for t in totals) for k in totals[0]}
    total["wall_s"] = time.perf_counter() - t_all
    try:
        stamp_path().write_text(json.dumps(_versions()) + "\n")
    except OSError as exc:  # a cache folder that cannot be written was replaced by a temporary one already
        print(f"fem-cell warmup: warning: cannot write {stamp_path()}: {exc.strerror}")
    print(f"fem-cell warmup: done in {total['wall_s']:.1f} s ({total['own']} kernels compiled, "
          f"{total['ffcx_builds']} forms built; the rest was loaded from the caches)", flush=True)
    return total
