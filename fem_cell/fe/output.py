"""ParaView output of FE fields on their (changing) meshes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import meshio
import numpy as np

from . import dolfinx_compat as compat

__all__ = ["write_function_vtu"]

#: VTK cell type -> meshio cell type name.
_VTK_TO_MESHIO = {5: "triangle", 22: "triangle6", 69: "triangle6"}


def write_function_vtu(path: str | Path, u: Any, name: str | None = None) -> Path:
    """Write a scalar Lagrange function (P1 or P2) on its mesh as a VTK ``.vtu``.

    The nodes are the dofs (``compat.vtk_mesh`` of the function space), so
    P2 fields are written as quadratic triangles.
    """
    path = Path(path)
    topo, types, x = compat.vtk_mesh(u.function_space)
    vtk_type = int(types[0])
    if vtk_type not in _VTK_TO_MESHIO:
        raise ValueError(f"write_function_vtu: unsupported VTK cell type {vtk_type}")
    n = int(topo[0])
    cells = np.asarray(topo).reshape(-1, n + 1)[:, 1:]
    values = u.x.array[: len(x)].real.copy()
    mesh = meshio.Mesh(np.asarray(x), [(_VTK_TO_MESHIO[vtk_type], cells)],
                       point_data={name or u.name or "u": values})
    meshio.write(path, mesh, file_format="vtu")
    return path
