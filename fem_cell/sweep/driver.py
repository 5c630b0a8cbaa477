"""The sweep driver: validate, lay out DIR, decide what (re)runs, run it on an engine, write rows and plots.

``DIR/`` after a sweep::

    sweep.toml          a copy of the sweep file
    runs/<point id>/    point.json (what was run), the point's normal outputs, log.txt, result.json
    results.csv         one row per point, appended as points finish
    <axis key>.png      each quantity against each numeric axis

Running the same sweep into the same DIR again keeps the points that
finished (status ``ok`` or ``failed``: a failure is a result, e.g. a
blow-up), resumes time-dependent points that stopped (Ctrl-C, SIGTERM, a
killed job, a crash) from their last checkpoint, and starts the others
afresh. A point folder that holds a different point (the sweep file or its
base scene changed) is an error, not silently mixed in.
"""

from __future__ import annotations

import fcntl
import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..errors import SceneError
from .engines import ENGINES, PointTask, default_workers, run_local, run_mpi
from .plots import plot_sweep, preload
from .results import FINISHED, ResultsFile, columns, make_row
from .spec import Sweep, load_sweep

__all__ = ["SweepReport", "RankError", "prepare", "run_sweep"]

#: Values printed on the progress line of a finished point.
ECHOED = {"run": ("area", "vx", "settled_area", "settled_vx"), "traveling": ("s0", "k", "area")}


@dataclass
class SweepReport:
    """What a sweep did: rows of results.csv, points skipped/resumed/started, plots, wall time."""

    out: Path
    rows: list[dict[str, str]] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    resumed: list[str] = field(default_factory=list)
    started: list[str] = field(default_factory=list)
    plots: list[Path] = field(default_factory=list)
    wall_time_s: float = 0.0

    def counts(self) -> dict[str, int]:
        c: dict[str, int] = {}
        for r in self.rows:
            c[r["status"]] = c.get(r["status"], 0) + 1
        return c

    @property
    def all_ok(self) -> bool:
        return all(r["status"] == "ok" for r in self.rows)


def _payload(sweep: Sweep, point) -> dict[str, Any]:
    return {"id": point.id, "kind": sweep.kind, "mode": sweep.mode, "values": point.values, "raw": point.raw,
            "source": point.scene.source, "base_dir": sweep.base_dir}


def _first_difference(a: Any, b: Any, prefix: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            d = _first_difference(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else k)
            if d:
                return d
        return ""
    return "" if a == b else f"{prefix} = {a!r} there, {b!r} now"


def _lock(out: Path):
    """Hold ``out/sweep.lock`` for the sweep: two sweeps writing into one folder would run points twice."""
    out.mkdir(parents=True, exist_ok=True)
    f = (out / "sweep.lock").open("a")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        raise SceneError(f"--out {out}: another fem-cell sweep is writing into it; wait for it to end, "
                         "or give another --out") from None
    return f


def prepare(sweep: Sweep, out: Path) -> tuple[list[PointTask], list[dict[str, str]], SweepReport]:
    """Lay out ``out`` and split the points into finished (kept rows) and tasks (resume or fresh)."""
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    if Path(sweep.source).resolve() != (out / "sweep.toml").resolve():
        shutil.copyfile(sweep.source, out / "sweep.toml")
    report = SweepReport(out=out)
    tasks, kept = [], []
    for i, point in enumerate(sweep.points):
        run_dir = runs / point.id
        payload = _payload(sweep, point)
        pj = run_dir / "point.json"
        if pj.is_file():
            old = json.loads(pj.read_text())
            new = json.loads(json.dumps(payload))
            for key in ("kind", "mode", "raw"):
                diff = _first_difference(old.get(key), new.get(key), "" if key == "raw" else key)
                if diff:
                    raise SceneError(f"{run_dir}: holds a point run with other settings ({diff}); "
                                     "write this sweep to another --out, or remove that folder")
            res_path = run_dir / "result.json"
            res = json.loads(res_path.read_text()) if res_path.is_file() else {}
            if res.get("status") in FINISHED:
                kept.append(make_row(sweep, res))
                report.skipped.append(point.id)
                continue
            if sweep.kind == "run" and (run_dir / "checkpoint.npz").is_file():
                tasks.append(PointTask(i, point.id, str(run_dir), resume=True))
                report.resumed.append(point.id)
                continue
        if run_dir.exists():  # a fresh start: nothing of an earlier attempt may mix into its outputs
            shutil.rmtree(run_dir)
        run_dir.mkdir(parents=True)
        pj.write_text(json.dumps(payload, indent=1) + "\n")
        tasks.append(PointTask(i, point.id, str(run_dir)))
        report.started.append(point.id)
    return tasks, kept, report


def run_sweep(path: str | Path, out: str | Path, engine: str = "local", workers: int | None = None,
              comm: Any = None, echo: Callable[[str], None] | None = print) -> SweepReport | None:
    """Run a sweep file into ``out``.

    Parameters
    ----------
    path : path
        The sweep TOML file (:mod:`fem_cell.sweep.spec`).
    out : path
        Output folder (created; a rerun into it skips and resumes, see the module docstring).
    engine : {"local", "mpi"}
        :mod:`fem_cell.sweep.engines`.
    workers : int, optional
        Points at once: on this host (local; default the cores), per rank (mpi; default 1).
    comm : mpi4py communicator, optional
        For ``engine = "mpi"``; default ``MPI.COMM_WORLD``. Every rank calls this function.
    echo : callable, optional
        Where the progress lines go (``None``: nowhere).

    Returns
    -------
    SweepReport or None
        On rank 0 (and with the local engine) the report; ``None`` on the other ranks.

    Raises
    ------
    SceneError
        An invalid sweep file or point (on every rank under MPI; rank 0 has the message).
    """
    if engine not in ENGINES:
        raise SceneError(f"--engine {engine!r}: allowed: {', '.join(ENGINES)}")
    if workers is not None and workers < 1:
        raise SceneError(f"--workers {workers}: must be an integer >= 1")
    say = echo or (lambda s: None)
    t0 = time.perf_counter()
    out = Path(out)
    if engine == "mpi":
        if comm is None:
            from mpi4py import MPI

            comm = MPI.COMM_WORLD
        # rank 0 validates and lays out DIR; the others learn whether to go on, and why not
        state: tuple = ("ok", "")
        failure: Exception | None = None
        if comm.rank == 0:
            try:
                sweep = load_sweep(path)
                lock = _lock(out)
                tasks, kept, report = prepare(sweep, out)
            except Exception as exc:  # whatever it is, the other ranks must not wait for work forever
                failure, state = exc, ("error", str(exc))
        state = comm.bcast(state, root=0)
        if state[0] == "error":
            raise failure if failure is not None else RankError(state[1])
        if comm.rank != 0:
            run_mpi([], workers or 1, lambda r: None, comm)
            return None
        n_slots = comm.size * (workers or 1)
    else:
        sweep = load_sweep(path)
        lock = _lock(out)
        tasks, kept, report = prepare(sweep, out)
        n_slots = workers or default_workers()
    if any(len(set(sweep.axes[x])) > 1 for x in sweep.numeric_axes):
        preload()  # of the plotting library, overlapping the points
    header = columns(sweep)
    table = ResultsFile(out / "results.csv", header, kept)
    rows = {r["point"]: r for r in kept}
    say(f"fem-cell sweep: {len(sweep.points)} points ({sweep.kind}, {sweep.combine} of "
        f"{', '.join(sweep.axes) or 'no axes'}) -> {out}/; {len(report.skipped)} finished before, "
        f"{len(report.resumed)} to resume, {len(report.started)} to start; engine {engine}, {n_slots} at a time")

    def on_result(res: dict) -> None:
        row = make_row(sweep, res)
        rows[row["point"]] = row
        table.append(row)
        wall = f", {float(row['wall_time_s']):.1f} s" if row["wall_time_s"] else ""
        main = ", ".join(f"{k} = {float(row[k]):.6g}" for k in ECHOED[sweep.kind] if row.get(k))
        say(f"[{len(rows)}/{len(sweep.points)}] {row['point']}: {row['status']}{wall}"
            + (f"; {main}" if main else "") + (f"; {row['message']}" if row["message"] else ""))

    try:
        if engine == "mpi":
            run_mpi(tasks, workers or 1, on_result, comm)
        else:
            run_local(tasks, n_slots, on_result)
        order = {p.id: i for i, p in enumerate(sweep.points)}
        report.rows = sorted(rows.values(), key=lambda r: order[r["point"]])
        ResultsFile(out / "results.csv", header, report.rows)  # the finished table, in point order
        report.plots = plot_sweep(out, sweep, report.rows)
        report.wall_time_s = time.perf_counter() - t0
        counts = ", ".join(f"{n} {s}" for s, n in sorted(report.counts().items()))
        say(f"done: {len(report.rows)} points ({counts}) in {report.wall_time_s:.1f} s; {out}/results.csv"
            + (f", plots {', '.join(p.name for p in report.plots)}" if report.plots else ""))
    finally:
        lock.close()
    return report


class RankError(SceneError):
    """Rank 0's error as the other ranks raise it: the CLI prints it once, on rank 0."""
