"""DIR/results.csv: one row per point, appended (and flushed) as each point finishes.

Columns: ``point``, one per axis (named by its key, e.g. ``model.beta``),
``status``, ``wall_time_s``, the values of the sweep's kind
:data:`RUN_VALUES` or :data:`TRAVELING_VALUES`, ``message``. Numbers are
written by ``repr`` (exact round trip); a missing value is an empty cell.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from .spec import Sweep, format_value

__all__ = ["FINISHED", "RUN_VALUES", "TRAVELING_VALUES", "columns", "make_row", "ResultsFile", "read_results"]

#: Values of a time-dependent point (from its summary.json, then the settled means of :mod:`.point`).
RUN_VALUES = ("t", "area", "perimeter", "xc", "vx", "vy", "settled_t0", "settled_area", "settled_perimeter",
              "settled_vx", "settled_vy")
#: Values of a traveling-domain point.
TRAVELING_VALUES = ("s0", "k", "area", "perimeter", "iterations", "converged")

#: Statuses of a point that a rerun of the sweep keeps; any other status (interrupted, error, crashed) reruns.
FINISHED = ("ok", "failed")


def columns(sweep: Sweep) -> list[str]:
    """The header of results.csv for ``sweep``."""
    values = TRAVELING_VALUES if sweep.kind == "traveling" else RUN_VALUES
    return ["point", *sweep.axes, "status", "wall_time_s", *values, "message"]


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return format_value(v)


def make_row(sweep: Sweep, result: Mapping[str, Any]) -> dict[str, str]:
    """The results.csv row (strings) of one point's result."""
    point = next(p for p in sweep.points if p.id == result["id"])
    vals = result.get("values") or {}
    row = {"point": point.id, **{k: format_value(v) for k, v in point.values.items()},
           "status": result["status"], "wall_time_s": _cell(result.get("wall_time_s")),
           "message": " ".join(str(result.get("message", "")).split())}
    for c in columns(sweep):
        row.setdefault(c, _cell(vals.get(c)))
    return row


class ResultsFile:
    """results.csv, rewritten atomically with the rows kept and then appended to row by row."""

    def __init__(self, path: str | Path, header: Sequence[str], rows: Iterable[Mapping[str, str]] = ()):
        self.path = Path(path)
        self.header = list(header)
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, self.header)
            w.writeheader()
            w.writerows(rows)
        os.replace(tmp, self.path)

    def append(self, row: Mapping[str, str]) -> None:
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, self.header).writerow(row)
            f.flush()
            os.fsync(f.fileno())


def read_results(path: str | Path) -> list[dict[str, str]]:
    """The rows of a results.csv as dicts of strings."""
    with Path(path).open(newline="") as f:
        return list(csv.DictReader(f))
