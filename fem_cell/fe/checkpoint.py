r"""The FE solver's checkpoint: :func:`save` and :func:`load` of an :class:`~fem_cell.fe.state.FEState`
and the b side (the levels of b and the mesh they live on), one ``.npz`` file.

b is saved with its dof coordinates and the contour its mesh came from; on load that contour is meshed
again (gmsh is deterministic, so this is the same mesh), the moving mesh's node positions restored, and
b read back by nearest dof. With what the next step and row build on (the step-size cap, the BDF2 level
``b^{n-1}`` and its step, the flux at the start of the next step, the previous diagnostics and mesh
balances) a resumed run repeats the uninterrupted one to the bit.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SceneError
from ..levelset.grid import Grid
from .actin import ActinSolver
from .boundary import BoundaryValues
from .stages import CellMeshes, Stages, spline_of
from .state import FEState, FluxAtStart

__all__ = ["save", "load"]

log = logging.getLogger(__name__)


def save(path: Path, state: FEState, solver: ActinSolver | None, meshes: CellMeshes | None) -> None:
    """Write ``state`` and the b side to ``path`` (npz)."""
    g = state.grid
    extra: dict[str, Any] = {}
    if solver is not None and solver.cell_mesh is not None:
        lv = solver.levels()
        extra = dict(b=lv.b1, b_dofs=lv.dofs, mesh_contour=state.mesh_contour, b2=lv.b2, have_b2=lv.have_b2,
                     dt_prev=lv.dt_prev if lv.dt_prev is not None else math.nan)
        if meshes is not None and meshes.moving is not None:
            # the moving mesh: the contour gmsh meshed (the same mesh again) and the node positions of the levels
            x1, x2 = solver.level_positions()
            extra.update(ale_contour=meshes.moving_contour, ale_x1=x1, ale_x2=x2)
        if state.flux_start is not None:
            fs = state.flux_start
            extra.update(flux_points=fs.values.points, flux_grad_b=fs.values.values,
                         flux_abs_integral=fs.abs_integral)
    np.savez(Path(path), psi=state.psi, t=state.t, steps=state.steps,
             grid=np.array([g.x0, g.y0, g.h, g.nx, g.ny]), dt_cap=state.dt_cap,
             diag_prev=np.array(state.diag_prev if state.diag_prev else [], dtype=float),
             mesh_prev=np.array(state.mesh_prev if state.mesh_prev else [], dtype=float), **extra)


def load(path: Path, initial: FEState, st: Stages, follow: bool) -> FEState:
    """The state saved at ``path``, the b side restored into ``st.solver`` and ``st.meshes``.

    The checkpoint's grid must be ``initial``'s (the same spacing and node counts; with ``follow``
    shifted by whole cells), else :class:`~fem_cell.errors.SceneError`.
    """
    from scipy.spatial import cKDTree

    with np.load(Path(path)) as z:
        g = z["grid"]
        s0 = initial.grid
        shift = (np.array([g[0] - s0.x0, g[1] - s0.y0]) / s0.h) if s0.h > 0 else np.zeros(2)
        same = (np.isclose(g[2], s0.h, rtol=1e-12, atol=0) and int(g[3]) == s0.nx and int(g[4]) == s0.ny
                and (np.allclose(shift, np.round(shift), atol=1e-6) if follow else np.allclose(shift, 0)))
        if not same:
            raise SceneError(f"{path}: the checkpoint's grid {g.tolist()} (x0, y0, h, nx, ny) differs from the "
                             f"scene's {[s0.x0, s0.y0, s0.h, s0.nx, s0.ny]}")
        state = replace(initial, grid=Grid(float(g[0]), float(g[1]), float(g[2]), int(g[3]), int(g[4])),
                        psi=z["psi"].copy(), t=float(z["t"]), steps=int(z["steps"]))
        if "dt_cap" in z:
            state = replace(state, dt_cap=float(z["dt_cap"]),
                            diag_prev=tuple(float(x) for x in z["diag_prev"]) or None,
                            mesh_prev=tuple(float(x) for x in z["mesh_prev"]) or None)
        s = st.solver
        if s is not None and "b" in z and len(z["mesh_contour"]):
            state = replace(state, mesh_contour=z["mesh_contour"].copy())
            ale = "ale_contour" in z and st.meshes.motion == "ale"
            contour = z["ale_contour"] if ale else z["mesh_contour"]
            cm = st.meshes.make(spline_of(st, contour, state.mesh_size, initial.h), state.mesh_size)
            s.set_mesh(cm)
            st.meshes.adopt(cm, contour.copy())
            if ale:
                s.restore_positions(z["ale_x1"], z["ale_x2"])
            dist, idx = cKDTree(z["b_dofs"]).query(s.V.tabulate_dof_coordinates()[:, :2])
            if "b2" in z:
                dt_prev = float(z["dt_prev"])
                s.set_levels(z["b"][idx], z["b2"][idx], bool(z["have_b2"]), None if math.isnan(dt_prev) else dt_prev)
            else:
                s.set_levels(z["b"][idx])
            if dist.max() > 1e-8:
                log.warning("fe: resumed b by nearest dof (mesh differs by %.3g)", dist.max())
            if "flux_points" in z:
                state = replace(state, flux_start=FluxAtStart(
                    BoundaryValues(z["flux_points"].copy(), z["flux_grad_b"].copy()), float(z["flux_abs_integral"])))
    return state
