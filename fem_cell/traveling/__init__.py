r"""The traveling-domain solution of section 4: the cell that keeps its shape and moves in +x at speed k.

In the frame moving with the cell::

    f div(b grad b) + k b_x - gamma b = 0 in Omega,   b = b0 on dOmega,   k cos(phi) = V_n on dOmega

with ``V_n`` of :func:`fem_cell.model.normal_speed` (``kappa = dphi/ds``).
The solution is the fixed point of the map ``T: g -> |grad b|(phi)``
(:mod:`.fixedpoint`), one application of which is a shape step
(:mod:`.shooting`, the ODE (4.3) for ``(s0, k)``), a field step
(:mod:`.fieldstep`, DOLFINx Newton on a gmsh mesh) and a smooth fit
(:mod:`.fits`).

Modules
-------
shooting   -- (4.3) by solve_ivp + root, from a quadrature-form initial guess
fieldstep  -- mesh the shape, solve for b, boundary flux (consistent FE flux or the paper's (b0 - b(Q))/h)
fits       -- degree-12 polynomial with the shift (4.4); cosine series
fixedpoint -- TravelingSettings, iterate (paper mode / fixed-point mode), TravelingResult
output     -- summary.json, history.csv, b for ParaView, PNG figures, boundary polygon file
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from .fixedpoint import MODES, TravelingResult, TravelingSettings, iterate, paper_initial_g
from .shooting import TravelingShape, circle_solution, solve_shape

__all__ = ["run_traveling", "settings_from_scene", "iterate", "TravelingSettings", "TravelingResult",
           "TravelingShape", "solve_shape", "circle_solution", "paper_initial_g", "MODES"]

log = logging.getLogger(__name__)


def settings_from_scene(scene: Any, mode: str = "paper", **options: Any) -> TravelingSettings:
    """:class:`TravelingSettings` from a scene's ``[traveling]`` and ``[method.fe]`` keys, then ``options``."""
    vals = dict(scene.values.get("traveling", {})) if scene is not None else {}
    kw: dict[str, Any] = {k: vals[k] for k in ("n", "m", "mesh_size", "adjust", "iterations", "tol", "mesher",
                                               "modes", "damping") if k in vals}
    if scene is not None:
        kw["degree"] = scene["method.fe.degree"]
        kw["curved"] = scene["method.fe.curved"]
    kw.update(options)
    kw["mode"] = mode
    unknown = set(kw) - set(TravelingSettings.__dataclass_fields__)
    if unknown:
        raise ValueError(f"run_traveling: unknown option(s) {sorted(unknown)}; allowed: "
                         f"{sorted(TravelingSettings.__dataclass_fields__)}")
    return TravelingSettings(**kw)


def run_traveling(scene: Any = None, mode: str = "paper", out_dir: str | Path | None = "out_traveling",
                  g0=None, progress: bool | None = None, quick: bool = False, **options: Any) -> TravelingResult:
    """Compute the traveling domain and write its outputs.

    Parameters
    ----------
    scene : fem_cell.scene.Scene, optional
        Gives the model parameters (``[model]``), the ``[traveling]`` settings,
        ``method.fe.degree``/``curved`` and ``output.fields``/``plots``;
        default: the paper's parameters.
    mode : {"paper", "fixed-point"}
        The published procedure (shift (4.4), 15 iterations) or the true fixed point of T.
    out_dir : path or None
        Output folder (``None``: write nothing).
    g0 : callable, optional
        Initial ``g(phi)``; default ``1 + phi/pi`` (the paper's).
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal).
    quick : bool
        A coarse, fast version (``m = 40``, ``n = 300``; for tests and quick studies);
        explicit ``options`` still win.
    **options
        Any :class:`TravelingSettings` field (``mesh_size``, ``n``, ``iterations``, ...).

    Returns
    -------
    TravelingResult
        ``.s0, .k, .area, .perimeter``, the shape, the last field, the history.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    from ..model import ModelParams

    params = scene.params if scene is not None else ModelParams()
    if quick:
        options = {"m": 40, "n": 300, "mesh_size": None, **options}
    st = settings_from_scene(scene, mode, **options)
    from tqdm import tqdm

    t0 = time.perf_counter()
    with tqdm(total=st.max_iterations, desc=f"traveling ({mode})", unit="it",
              disable=None if progress is None else not progress) as bar:
        def cb(rec: dict) -> None:
            bar.update(1)
            bar.set_postfix(s0=f"{rec['s0']:.6f}", k=f"{rec['k']:.5f}", res=f"{rec['residual']:.1e}")

        result = iterate(params, st, g0=g0 or paper_initial_g, callback=cb)
    wall = time.perf_counter() - t0
    if out_dir is not None:
        from .output import write_outputs

        fields = plots = True
        if scene is not None:
            fields, plots = scene["output.fields"], scene["output.plots"]
        write_outputs(Path(out_dir), result, fields=fields, plots=plots,
                      extra={"wall_time_s": wall, "scene": scene.source if scene is not None else "<defaults>"})
    return result
