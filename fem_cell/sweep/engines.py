"""Engines: where the points of a sweep run.

Both engines start every point as its own process
(``python -m fem_cell.sweep.point RUN_DIR``, :mod:`.point`): a fresh
interpreter with its own DOLFINx/PETSc state and a singleton MPI, never a
fork of a process that has them loaded. They differ only in who starts it:

``local``
    This process keeps up to ``workers`` points running at once (default:
    the cores it may use) and starts the next as one finishes.
``mpi``
    Under ``mpirun -n N`` (or ``srun``), every rank keeps up to ``workers``
    points running (default 1). Rank 0 hands the points out one at a time as
    slots free up (dynamic balancing: points of unequal cost do not leave
    ranks idle), runs points itself too, and receives every result, so that
    it alone writes results.csv. The ranks wait by polling with short
    sleeps, not in blocking MPI calls, which would spin a core that a point
    needs.

A point's process is started with the MPI launcher's environment variables
removed, so that its DOLFINx initialises MPI as a singleton instead of
joining the launcher's job as a second copy of its parent's rank.
"""

from __future__ import annotations

import collections
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

__all__ = ["ENGINES", "PointTask", "default_workers", "run_local", "run_mpi", "crash_result"]

ENGINES = ("local", "mpi")
#: Seconds between polls of the running points (and of MPI messages).
POLL_S = 0.05
#: Environment variables of MPI launchers (OpenMPI, PMIx, Slurm's PMI) a point process must not inherit.
LAUNCHER_ENV_PREFIXES = ("OMPI_", "PMIX_", "PMI_", "MPI_LOCALNRANKS", "MPI_LOCALRANKID", "HYDRA_", "I_MPI_")
TAG_TASK, TAG_RESULT, TAG_STOP = 11, 12, 13

Result = dict[str, Any]
OnResult = Callable[[Result], None]


@dataclass(frozen=True)
class PointTask:
    """What a slot needs to run one point."""

    index: int
    id: str
    run_dir: str
    resume: bool = False


def default_workers() -> int:
    """The number of cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _child_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith(LAUNCHER_ENV_PREFIXES)}


def crash_result(task: PointTask, returncode: int | None) -> Result:
    """The result of a point whose process ended without writing result.json."""
    log = Path(task.run_dir) / "log.txt"
    last = ""
    if log.is_file():
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
        last = lines[-1] if lines else ""
    how = (f"killed by signal {-returncode}" if returncode is not None and returncode < 0
           else f"exited with code {returncode}")
    return {"id": task.id, "status": "crashed", "message": f"the point's process {how}" + (f": {last}" if last else ""),
            "wall_time_s": None, "resumed": task.resume, "values": {}}


class Slots:
    """Up to ``n`` point processes running at once on this host."""

    def __init__(self, n: int):
        self.n = max(1, int(n))
        self.running: dict[subprocess.Popen, tuple[PointTask, float]] = {}
        self._env = _child_env()

    def free(self) -> int:
        return self.n - len(self.running)

    def start(self, task: PointTask) -> None:
        run_dir = Path(task.run_dir)
        (run_dir / "result.json").unlink(missing_ok=True)
        with (run_dir / "log.txt").open("a") as log:
            cmd = [sys.executable, "-m", "fem_cell.sweep.point", str(run_dir)] + (["--resume"] if task.resume else [])
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    env=self._env)
        self.running[proc] = (task, time.perf_counter())

    def poll(self) -> list[Result]:
        """Results of the points that finished since the last call."""
        done = []
        for proc, (task, t0) in list(self.running.items()):
            rc = proc.poll()
            if rc is None:
                continue
            del self.running[proc]
            res = _read_result(task, rc)
            res["wall_time_s"] = time.perf_counter() - t0  # the whole process: start-up and imports included
            _write_result(task, res)  # what a rerun reads back for this point's row
            done.append(res)
        return done

    def interrupt(self, timeout: float = 60.0) -> list[Result]:
        """Ask every running point to stop (SIGINT: it saves its state), wait for them, return their results."""
        for proc in self.running:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        t_end = time.monotonic() + timeout
        for proc in self.running:
            try:
                proc.wait(max(0.1, t_end - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        return self.poll()


def _write_result(task: PointTask, res: Result) -> None:
    path = Path(task.run_dir) / "result.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(res, indent=2) + "\n")
    os.replace(tmp, path)


def _read_result(task: PointTask, returncode: int) -> Result:
    path = Path(task.run_dir) / "result.json"
    try:
        res = json.loads(path.read_text())
    except (OSError, ValueError):
        return crash_result(task, returncode)
    return res if res.get("id") == task.id else crash_result(task, returncode)


def run_local(tasks: Iterable[PointTask], workers: int, on_result: OnResult) -> None:
    """Run ``tasks`` on this host, ``workers`` at a time; ``on_result`` gets each result as its point ends.

    On KeyboardInterrupt (Ctrl-C, or SIGTERM turned into one by the CLI) the
    running points are stopped with their state saved, their results passed
    on, and the interrupt re-raised.
    """
    queue = collections.deque(tasks)
    slots = Slots(workers)
    try:
        while queue or slots.running:
            while queue and slots.free():
                slots.start(queue.popleft())
            for res in slots.poll():
                on_result(res)
            time.sleep(POLL_S)
    except KeyboardInterrupt:
        for res in slots.interrupt():
            on_result(res)
        raise


def run_mpi(tasks: Iterable[PointTask], workers: int, on_result: OnResult, comm: Any) -> None:
    """Run ``tasks`` over the ranks of ``comm``, ``workers`` points at a time per rank.

    Every rank calls this; ``tasks`` and ``on_result`` matter on rank 0 only,
    which hands the tasks out and receives every result. Returns when all
    points have finished, on every rank.
    """
    if comm.rank != 0:
        _mpi_worker(workers, comm)
        return
    from mpi4py import MPI

    queue = collections.deque(tasks)
    total, done = len(queue), 0
    slots = Slots(workers)
    outstanding = {r: 0 for r in range(1, comm.size)}
    try:
        for r in outstanding:  # every remote slot gets a point to start with
            while queue and outstanding[r] < workers:
                comm.send(queue.popleft(), dest=r, tag=TAG_TASK)
                outstanding[r] += 1
        while done < total:
            while queue and slots.free():
                slots.start(queue.popleft())
            for res in slots.poll():
                done += 1
                on_result(res)
            while comm.iprobe(source=MPI.ANY_SOURCE, tag=TAG_RESULT):
                status = MPI.Status()
                res = comm.recv(tag=TAG_RESULT, status=status)
                r = status.Get_source()
                outstanding[r] -= 1
                done += 1
                on_result(res)
                if queue:
                    comm.send(queue.popleft(), dest=r, tag=TAG_TASK)
                    outstanding[r] += 1
            time.sleep(POLL_S)
    except KeyboardInterrupt:
        for res in slots.interrupt():
            on_result(res)
        raise
    finally:
        for r in outstanding:
            comm.send(None, dest=r, tag=TAG_STOP)


def _mpi_worker(workers: int, comm: Any) -> None:
    slots = Slots(workers)
    try:
        while True:
            if comm.iprobe(source=0, tag=TAG_TASK):
                slots.start(comm.recv(source=0, tag=TAG_TASK))
                continue
            for res in slots.poll():
                comm.send(res, dest=0, tag=TAG_RESULT)
            if not slots.running and comm.iprobe(source=0, tag=TAG_STOP):
                comm.recv(source=0, tag=TAG_STOP)
                return
            time.sleep(POLL_S)
    except KeyboardInterrupt:
        slots.interrupt()
        raise
