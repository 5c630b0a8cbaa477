"""Studies: convergence, work-precision, stability map, long-time behaviour.

Each study takes a scene and an output folder, sizes itself (end time, grid
extent, levels) from what it measures and says so, and writes a CSV, a PNG
and a short markdown summary. ``fem-cell study NAME SCENE [--quick]``.
"""

from .convergence import convergence
from .longtime import longtime
from .stability import stability
from .work_precision import work_precision

__all__ = ["STUDIES", "convergence", "work_precision", "stability", "longtime"]

#: Study name -> function(scene, out_dir, quick) used by the CLI.
STUDIES = {
    "convergence": convergence,
    "work-precision": work_precision,
    "stability": stability,
    "long-time": longtime,
}
