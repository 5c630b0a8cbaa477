"""The finite-element moving-boundary solver (issue 5).

* :mod:`fem_cell.fe.exact`   -- exact and reference solutions used to verify it
"""

from __future__ import annotations

__all__: list[str] = []
