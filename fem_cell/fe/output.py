"""ParaView output of FE fields on their (changing) meshes, through DOLFINx's own VTK writer.

Every output of b is on a new mesh. DOLFINx's ``VTKFile`` writes the mesh
of the function with each step (P1, or P2 as Lagrange triangles on straight
or curved cells), but a ``VTKFile`` can only be opened for writing from its
first step, which a resumed run cannot do. So each output is its own
one-step ``VTKFile`` (``fe_b/b_NNNN.pvd`` and the ``.pvtu``/``.vtu`` it
lists), and the run's time series ``fe_b.pvd`` lists those datasets.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from . import dolfinx_compat as compat
from ..io import iter_pvd

__all__ = ["write_function_vtk"]


def write_function_vtk(folder: str | Path, stem: str, u: Any, t: float) -> Path:
    """Write a Lagrange function on its mesh at time ``t`` as ``folder/stem.pvd`` (DOLFINx ``VTKFile``).

    Parameters
    ----------
    folder : path
        Created if needed.
    stem : str
        File name without suffix, e.g. ``b_0003``.
    u : dolfinx.fem.Function
        Scalar Lagrange function (degree 1 or 2, any geometry degree); its
        ``name`` is the name of the point data.
    t : float
        Time of the step.

    Returns
    -------
    Path
        The dataset file the one-step ``.pvd`` lists (``.pvtu``), for the
        run's own collection.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    pvd = folder / f"{stem}.pvd"
    compat.write_vtk(str(pvd), u, t)
    ((_, dataset),) = iter_pvd(pvd)
    return dataset
