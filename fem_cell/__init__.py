"""fem_cell: a 2D crawling-cell moving boundary problem, by finite elements and finite differences.

Pipeline modules (each readable alone):

* :mod:`fem_cell.model`   -- parameters and the normal speed V_n (the physics, in one place)
* :mod:`fem_cell.shapes`  -- the paper's initial shapes and polygon files
* :mod:`fem_cell.gmsh_geo` -- gmsh once per process; ``.geo`` files (``meshes/``): parameters, boundary polygon
* :mod:`fem_cell.scene`   -- TOML scene files, validated
* :mod:`fem_cell.levelset` -- the level set on the background grid (distance, ENO, reinit, geometry, contours)
* :mod:`fem_cell.fe`      -- the FE pipeline (gmsh meshing, DOLFINx Newton for b, boundary flux, the DOLFINx adapter)
* :mod:`fem_cell.io`      -- diagnostics, summaries, field writers
* :mod:`fem_cell.cli`     -- the ``fem-cell`` command
"""

from . import _runtime  # noqa: F401  (environment first: threads, JIT cache, logging)

__version__ = "0.1.0"

__all__ = ["__version__"]
