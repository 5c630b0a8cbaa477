r"""The commands: ``fem-cell traveling`` (the traveling domain, ``--stability``, ``--continue KEY=A:B``).

Each driver reads its settings from a scene (:func:`~fem_cell.traveling.settings.settings_from_scene`), runs
the numerics with a progress bar and writes the outputs; the numerics and the writers know nothing of scenes.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..model import ModelParams
from .branch import Branch, BranchPoint, branch_targets, check_points_step, parse_range
from .branch_output import write_branch
from .branch_solver import continue_branch
from .fixedpoint import TravelingResult, iterate, paper_initial_g
from .modes import Spectrum
from .output import write_outputs
from .settings import DEFAULT_MODE, MODES, QUICK, STABILITY_EDGES, settings_from_scene
from .stability import branch_stability_hook, check_edges, spectrum_with_edges
from .stability_output import write_spectrum

__all__ = ["run_traveling", "run_stability", "run_continuation"]


def _source(scene: Any) -> str:
    return scene.source if scene is not None else "<defaults>"


def run_traveling(scene: Any = None, mode: str = DEFAULT_MODE, out_dir: str | Path | None = "out_traveling",
                  g0=None, progress: bool | None = None, quick: bool = False, **options: Any) -> TravelingResult:
    """Compute the traveling domain and write its outputs.

    Parameters
    ----------
    scene : fem_cell.scene.Scene, optional
        Gives the model parameters (``[model]``), the ``[traveling]`` settings,
        ``method.fe.degree``/``curved`` and ``output.fields``/``plots``;
        default: the paper's parameters.
    mode : {"paper", "fixed-point"}
        The published procedure (shift (4.4), 15 iterations) or the true fixed point of T (the default).
    out_dir : path or None
        Output folder (``None``: write nothing).
    g0 : callable, optional
        Initial ``g(phi)``; default ``1 + phi/pi`` (the paper's).
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal).
    quick : bool
        A coarse, fast version (:data:`~fem_cell.traveling.settings.QUICK`; for tests and quick studies);
        explicit ``options`` still win.
    **options
        Any :class:`~fem_cell.traveling.settings.TravelingSettings` field (``mesh_size``, ``n``, ...).

    Returns
    -------
    TravelingResult
        ``.s0, .k, .area, .perimeter``, the shape, the last field, the history.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    params = scene.params if scene is not None else ModelParams()
    if quick:
        options = {**QUICK, **options}
    st = settings_from_scene(scene, mode, **options)
    t0 = time.perf_counter()
    with tqdm(total=st.max_iterations, desc=f"traveling ({mode})", unit="it",
              disable=None if progress is None else not progress) as bar:
        def cb(rec: dict) -> None:
            bar.update(1)
            bar.set_postfix(s0=f"{rec['s0']:.6f}", k=f"{rec['k']:.5f}", res=f"{rec['residual']:.1e}")

        result = iterate(params, st, g0=g0 or paper_initial_g, callback=cb)
    wall = time.perf_counter() - t0
    if out_dir is not None:
        fields = plots = True
        if scene is not None:
            fields, plots = scene["output.fields"], scene["output.plots"]
        write_outputs(Path(out_dir), result, fields=fields, plots=plots,
                      extra={"wall_time_s": wall, "scene": _source(scene)})
    return result


def run_stability(result: TravelingResult, edges: int = STABILITY_EDGES,
                  out_dir: str | Path | None = None) -> Spectrum:
    """``fem-cell traveling --stability``: the spectrum around a computed traveling domain on a mesh with
    ``edges`` boundary vertices, written to ``out_dir`` if given.

    Raises
    ------
    SceneError
        For ``edges`` outside 12 .. 400.
    """
    check_edges(edges)
    sp = spectrum_with_edges(result.params, result.shape, edges)
    if out_dir is not None:
        write_spectrum(out_dir, sp, extra={"edges": edges, "mesh_size": result.perimeter / edges, "s0": result.s0,
                                           "k": result.k, "area": result.area})
    return sp


def run_continuation(scene: Any, spec: str, points: int | None = None, step: float | None = None,
                     out_dir: str | Path | None = "out_branch", progress: bool | None = None,
                     stability_edges: int | None = None, **options: Any) -> Branch:
    """``fem-cell traveling --continue KEY=A:B``: the branch from a scene's parameters and settings.

    Parameters
    ----------
    scene : Scene or None
        ``[model]`` (the other parameters), ``[traveling]`` (mesh, ``n``, ``modes``, ``tol``), ``method.fe``.
    spec : str
        ``"KEY=A:B"`` (see :func:`~fem_cell.traveling.branch.parse_range`).
    points, step : optional
        Equally spaced points, or the parameter step.
    out_dir : path or None
        Where branch.csv, branch.png, shapes.png, summary.json go.
    stability_edges : int, optional
        Also the leading eigenvalues at every point (:func:`~fem_cell.traveling.stability.branch_stability_hook`),
        on a mesh with this many boundary vertices.
    **options
        :class:`~fem_cell.traveling.settings.TravelingSettings` fields overriding the scene's.

    Raises
    ------
    SceneError
        Bad spec or no traveling domain at ``A``.
    """
    key, a, b = parse_range(spec)
    check_points_step(points, step)
    base = scene.params if scene is not None else ModelParams()
    st = settings_from_scene(scene, "fixed-point", **{"mesher": "mapped", **options})
    on_point = None
    if stability_edges is not None:
        check_edges(stability_edges)
        on_point = branch_stability_hook(stability_edges)
    t0 = time.perf_counter()
    with tqdm(total=len(branch_targets(a, b, points, step)), desc=f"branch in {key}", unit="pt",
              disable=None if progress is None else not progress) as bar:
        def cb(pt: BranchPoint) -> None:
            bar.update(1)
            bar.set_postfix({key: f"{pt.value:.4g}", "s0": f"{pt.s0:.5f}", "k": f"{pt.k:.5f}"})

        branch = continue_branch(base, key, a, b, points=points, step=step, settings=st, on_point=on_point,
                                 callback=cb)
    if out_dir is not None:
        write_branch(Path(out_dir), branch, extra={"wall_time_s": time.perf_counter() - t0,
                                                    "scene": _source(scene)})
    return branch
