"""Sweeps and ensembles: ``fem-cell sweep SWEEP.toml --out DIR [--engine local|mpi] [--workers N]``.

A sweep runs a family of scenes, one per point of a product (or zip) of
axes over scene keys, each point an independent run in its own process:

* :mod:`.spec`    -- the sweep file, its points, validation before anything runs
* :mod:`.point`   -- one point in its own process (``python -m fem_cell.sweep.point``), its result
* :mod:`.engines` -- ``local`` (processes on this host) and ``mpi`` (ranks of ``mpirun``/``srun``)
* :mod:`.results` -- DIR/results.csv, a row per point as it finishes
* :mod:`.plots`   -- each quantity against each numeric axis
* :mod:`.driver`  -- DIR's layout, skip/resume on a rerun, :func:`run_sweep`

See docs/sweeps.md.
"""

from __future__ import annotations

from .driver import SweepReport, run_sweep
from .results import read_results
from .spec import Sweep, SweepPoint, load_sweep

__all__ = ["run_sweep", "SweepReport", "load_sweep", "Sweep", "SweepPoint", "read_results"]
