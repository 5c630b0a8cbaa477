"""Level-set core on the Cartesian background grid (paper section 3).

Modules (arrays are ``(nx, ny)``, ij-indexed, negative inside the cell):

* :mod:`.grid`         -- :class:`Grid`, the node grid
* :mod:`.distance`     -- signed distance to polygons (initialisation)
* :mod:`.advect`       -- the paper's ENO2 + Heun transport and the normal-motion form; CFL step
* :mod:`.reinit`       -- Sussman-Smereka-Osher reinitialisation with the Russo-Smereka subcell fix
* :mod:`.geometry`     -- normals, angle, curvature, areas, perimeters, centroids, velocity
* :mod:`.contour`      -- zero contours as closed polygons (scikit-image), topology
* :mod:`.extension`    -- speed extension from boundary points to the grid
* :mod:`.curvature_si` -- semi-implicit curvature motion (Smereka 2003 splitting)
* :mod:`.window`       -- the moving window (shift by whole cells)
"""

from .advect import advect_eno2, advect_normal, cfl_dt, eno2_rhs, godunov_norm, normal_rhs
from .curvature_si import SemiImplicitCurvature
from .contour import ContourSet, contour_set, zero_contours
from .distance import signed_distance
from .geometry import (
    area_subcell,
    area_vertex_count,
    centroid_area,
    centroid_psi_weighted,
    centroid_velocity,
    curvature,
    normal_angle,
    normals,
    perimeter_contour,
    perimeter_delta,
    perimeter_div_n,
)
from .extension import extend_from_boundary
from .grid import Grid
from .reinit import interface_displacement, reinitialize
from .window import recenter, shift_array

__all__ = [
    "Grid",
    "signed_distance",
    "eno2_rhs",
    "advect_eno2",
    "normal_rhs",
    "advect_normal",
    "godunov_norm",
    "cfl_dt",
    "normals",
    "normal_angle",
    "curvature",
    "area_vertex_count",
    "area_subcell",
    "perimeter_div_n",
    "perimeter_delta",
    "perimeter_contour",
    "centroid_psi_weighted",
    "centroid_area",
    "centroid_velocity",
    "ContourSet",
    "contour_set",
    "zero_contours",
    "reinitialize",
    "interface_displacement",
    "extend_from_boundary",
    "SemiImplicitCurvature",
    "recenter",
    "shift_array",
]
