"""Which MPI process this is, read from the launcher's environment (no MPI call, nothing initialised).

fem_cell runs are serial: one process steps one cell (its meshes live on
``MPI.COMM_SELF``). Started as ``mpirun -n N fem-cell run ...``, each of the
N processes would run the whole scene and write the same folder, so
:func:`refuse_parallel` stops them with one line instead. Parameter sweeps,
where each process takes its own points, use :func:`world` to split the work.
"""

from __future__ import annotations

import os

from .errors import SceneError

__all__ = ["world", "refuse_parallel"]

#: (rank, size) variables that the launchers set in each process: Open MPI's mpirun, MPICH/Hydra and Intel MPI
#: (PMI). Not Slurm's: a batch script of an allocation with several tasks has them too, as one process.
_ENV = (("OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE"), ("PMI_RANK", "PMI_SIZE"))


def world() -> tuple[int, int]:
    """``(rank, size)`` of this process in the MPI job that started it; ``(0, 1)`` outside one."""
    for rank, size in _ENV:
        if size in os.environ:
            try:
                return int(os.environ.get(rank, "0")), int(os.environ[size])
            except ValueError:
                continue
    return 0, 1


def refuse_parallel(command: str) -> None:
    """Raise :class:`SceneError` (exit 2) when started as more than one MPI process.

    Only rank 0's message is meant to be read: the other ranks raise the same
    error with an empty message (the CLI prints nothing for them).
    """
    rank, size = world()
    if size <= 1:
        return
    raise SceneError(f"fem-cell {command}: started as {size} MPI processes (e.g. mpirun -n {size}); a fem_cell "
                     f"{command} is one serial process, and {size} copies would write the same folder: start it "
                     "without mpirun" if rank == 0 else "")
