"""Exceptions that end a run with one clear message (the CLI maps them to exit codes: 2 bad input, 3 stopped)."""

from __future__ import annotations


class FemCellError(Exception):
    """Base class: a problem the user can act on; the CLI prints it without a traceback."""

    exit_code = 1


class SceneError(FemCellError):
    """The scene file (or a ``--set`` override) is invalid. Exit code 2."""

    exit_code = 2


class DependencyError(FemCellError):
    """A required library is missing or of a version fem_cell does not support. Exit code 2."""

    exit_code = 2


class GeoFileError(FemCellError):
    """A gmsh ``.geo`` file cannot be used. Exit code 2.

    It is missing, gmsh rejects it, it is not one plane surface bounded by one
    closed curve loop, or it was given a parameter it does not declare.
    """

    exit_code = 2


class SolverFailure(FemCellError):
    """A run stopped: blow-up, Newton failure, topology change, cell left the grid.

    The message says what happened, at which time, and how to resume or
    change the scene; every output written so far is kept. Exit code 3.
    """

    exit_code = 3

    def __init__(self, message: str, t: float | None = None, step: int | None = None):
        super().__init__(message)
        self.t = t
        self.step = step


class CheckpointError(FemCellError):
    """A checkpoint (or the run folder to resume) is missing, truncated or damaged. Exit code 2."""

    exit_code = 2


class RunInterrupted(FemCellError):
    """SIGTERM or SIGINT stopped a run after a whole step: checkpoint and summary are written. Exit code 3."""

    exit_code = 3

    def __init__(self, message: str, signal_name: str, t: float | None = None):
        super().__init__(message)
        self.signal_name = signal_name
        self.t = t
