"""The ``[method.fe]`` settings of a scene as one typed object: :class:`FEOptions`."""

from __future__ import annotations

from dataclasses import dataclass

from ..scene import Scene, options_from_section
from ..schema import SCHEMA

__all__ = ["FEOptions", "COUPLINGS", "MESH_SMOOTHING", "MESH_BOUNDARY"]

#: The time couplings of the step (``method.fe.coupling``).
COUPLINGS = SCHEMA["method.fe"]["coupling"].choices

#: gmsh smoothing passes by geometry order: none for straight meshes (half of gmsh's time; smallest angle
#: 33 instead of 38 degrees), one for curved P2 meshes, whose pointwise flux needs it (docs/performance.md).
MESH_SMOOTHING = {1: 0, 2: 1}
#: How the stepper hands its polygons to gmsh: as a discrete curve (fewer API calls; docs/performance.md).
MESH_BOUNDARY = "discrete"


@dataclass(frozen=True)
class FEOptions:
    """The ``[method.fe]`` settings; keys, defaults and bounds are those of :data:`fem_cell.schema.SCHEMA`.

    No field has a default of its own: :meth:`from_scene` fills every one from a validated scene.
    """

    mesh_size: float
    degree: int
    curved: bool
    time_scheme: str
    curvature: str
    cfl: float
    reinit_every: int
    newton_rtol: float
    newton_max_it: int
    coupling: str
    outside: str
    transfer: str
    mesh_motion: str
    transport: str
    extension: str
    contour: str
    reinit_area: str
    curvature_order: int

    @classmethod
    def from_scene(cls, scene: Scene) -> "FEOptions":
        """The options of a validated scene (the scene has checked types, choices and bounds)."""
        return options_from_section(cls, scene, "method.fe")

    @property
    def order(self) -> int:
        """Geometry order of the cell mesh (2: curved boundary cells)."""
        return 2 if self.curved else 1

    @property
    def semi_implicit(self) -> bool:
        """Whether the curvature term is moved by the semi-implicit step."""
        return self.curvature == "semi-implicit"

    @property
    def b_scheme(self) -> str:
        """The time scheme of b: ``time_scheme``, or BDF2 with the second-order coupling."""
        return "bdf2" if self.coupling == "second" else self.time_scheme

    @property
    def effective_mesh_motion(self) -> str:
        """The mesh motion in effect: curved meshes are remeshed every step (their boundary edges are arcs)."""
        return "remesh" if self.curved else self.mesh_motion
