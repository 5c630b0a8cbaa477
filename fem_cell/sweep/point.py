"""One point of a sweep, in its own process: ``python -m fem_cell.sweep.point RUN_DIR [--resume]``.

The engines start this module once per point, so that each point has its
own interpreter, DOLFINx/PETSc/gmsh state and MPI (a singleton, i.e.
``COMM_WORLD`` = ``COMM_SELF``): nothing one point does can leak into
another, and a point that crashes takes only itself down.

``RUN_DIR/point.json`` (written by the driver) says what to run; the point
writes the normal outputs of its kind into ``RUN_DIR`` and, last,
``RUN_DIR/result.json``: ``status`` (``ok``, ``failed``: the solver
stopped, e.g. a blow-up; ``interrupted``; ``error``: anything else),
``message``, ``wall_time_s`` (from this module's start; the engine
replaces it by the whole process's, start-up included) and the values of its row of results.csv.
SIGTERM (a batch system's time limit) and the death of the parent process
stop the point like Ctrl-C: the run writes its summary and checkpoint,
from which the next sweep resumes.
"""

from __future__ import annotations

import time

_T_START = time.perf_counter()  # before the heavy imports: they are part of a point's cost

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import traceback  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

__all__ = ["SETTLED_FRACTION", "SETTLED_MIN_ROWS", "run_point", "settled_means", "main"]

#: The settled means are taken over the last part of the run, t >= (1 - SETTLED_FRACTION) T ...
SETTLED_FRACTION = 0.5
#: ... when the run reached T and that window holds at least this many diagnostics rows.
SETTLED_MIN_ROWS = 10


def settled_means(diagnostics: Path, T: float) -> dict[str, float]:
    """Means of area and perimeter and the centroid velocity over the last part of a finished run.

    The window is ``t >= (1 - SETTLED_FRACTION) T``; the velocity is the
    least-squares slope of the centroid against t there. Rows a resumed run
    wrote again (t not increasing) are replaced by the later ones. Empty
    (``{}``) when the window has fewer than :data:`SETTLED_MIN_ROWS` rows.
    """
    import numpy as np

    from ..io import read_diagnostics

    d = read_diagnostics(diagnostics)
    t = d["t"]
    keep: list[int] = []
    for i in range(len(t)):  # a resume re-writes the rows after its checkpoint: keep the later ones
        while keep and t[keep[-1]] >= t[i]:
            keep.pop()
        keep.append(i)
    t0 = (1.0 - SETTLED_FRACTION) * T
    idx = np.array([i for i in keep if t[i] >= t0 - 1e-12 * T], dtype=int)
    if len(idx) < SETTLED_MIN_ROWS or t[keep[-1]] < T * (1 - 1e-9):
        return {}
    tw = t[idx]
    return {"settled_t0": float(t0), "settled_area": float(d["area"][idx].mean()),
            "settled_perimeter": float(d["perimeter"][idx].mean()),
            "settled_vx": float(np.polyfit(tw, d["xc"][idx], 1)[0]),
            "settled_vy": float(np.polyfit(tw, d["yc"][idx], 1)[0])}


def _run_values(out: Path, scene: Any, status: str) -> dict[str, Any]:
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    vals = {k: summary.get(k) for k in ("t", "area", "perimeter", "xc", "vx", "vy")}
    settled = summary.get("settled")
    if isinstance(settled, dict):  # the run's own settled state, when its summary gives one
        vals.update({k if k.startswith("settled_") else f"settled_{k}": v for k, v in settled.items()})
    elif status == "ok" and (out / "diagnostics.csv").is_file():
        vals.update(settled_means(out / "diagnostics.csv", scene.T))
    return vals


def run_point(run_dir: Path, resume: bool = False) -> dict[str, Any]:
    """Run the point described by ``run_dir/point.json``; return (and write) its ``result.json``."""
    from ..errors import RunInterrupted, SolverFailure
    from ..io import write_summary
    from ..scene import scene_from_dict

    point = json.loads((run_dir / "point.json").read_text())
    status, message, vals = "ok", "", {}
    scene = None
    try:
        scene = scene_from_dict(point["raw"], source=point["source"], base_dir=Path(point["base_dir"]))
        if point["kind"] == "traveling":
            from ..traveling import run_traveling

            res = run_traveling(scene, mode=point["mode"], out_dir=run_dir, progress=False)
            vals = {"s0": res.s0, "k": res.k, "area": res.area, "perimeter": res.perimeter,
                    "iterations": len(res.history), "converged": bool(res.converged)}
        else:
            from ..methods import load_stepper, make_stepper
            from ..timeloop import run

            ck = run_dir / "checkpoint.npz"
            resume = resume and ck.is_file()
            stepper = load_stepper(scene, ck) if resume else make_stepper(scene)
            run(scene, stepper, run_dir, progress=False, resume=resume)
    except SolverFailure as exc:
        status, message = "failed", str(exc)
    except RunInterrupted as exc:  # a signal inside the time loop: it wrote the checkpoint and says how to resume
        status, message = "interrupted", str(exc)
    except KeyboardInterrupt:
        status, message = "interrupted", "interrupted (signal or the sweep stopped)"
    except Exception as exc:  # a bug or an unexpected failure of this point: recorded, the others go on
        status, message = "error", f"{type(exc).__name__}: {exc}"
        traceback.print_exc()
    if point["kind"] == "run":  # from the summary the time loop wrote, whatever happened
        vals = _run_values(run_dir, scene, status) if scene is not None else {}
    result = {"id": point["id"], "status": status, "message": " ".join(message.split()),
              "wall_time_s": time.perf_counter() - _T_START, "resumed": bool(resume), "values": vals or {}}
    write_summary(run_dir / "result.json", result)
    return result


def _stop_with_parent() -> None:
    """Interrupt this process when its parent (the engine) dies, so that the run saves its state."""
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os.kill(os.getpid(), signal.SIGINT)
                return

    threading.Thread(target=watch, daemon=True).start()


def _sigterm(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the point process; the exit code is 0 whenever result.json was written."""
    ap = argparse.ArgumentParser(prog="python -m fem_cell.sweep.point", description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--resume", action="store_true", help="continue from run_dir/checkpoint.npz")
    args = ap.parse_args(argv)
    # the engine stops a point with SIGINT: a process started in the background inherits it ignored
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _sigterm)
    _stop_with_parent()
    import fem_cell  # noqa: F401  (threads, caches, logging before numba/DOLFINx)

    res = run_point(args.run_dir, resume=args.resume)
    print(f"{res['id']}: {res['status']} {res['message']}".rstrip(), file=sys.stderr)
    return 130 if res["status"] == "interrupted" else 0


if __name__ == "__main__":
    sys.exit(main())
