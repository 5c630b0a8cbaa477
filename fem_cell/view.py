"""Pictures of a finished run, drawn with pyvista off-screen from the run's own ParaView files.

``fem-cell view DIR`` (or ``output.view = true`` in the scene) reads

* ``DIR/fields/fe_b.pvd`` (FE: b on each cell mesh) or ``DIR/fields/fd.pvd``
  (FD: b and psi on the grid, cut to the cell ``psi < 0``),
* ``DIR/fields/fe_psi.pvd`` (FE: the level-set grid) and
* ``DIR/boundary.pvd`` (the boundary at every output),

and writes

* ``DIR/cell.png``: b coloured on the cell mesh inside the level-set grid at
  the last output, with the boundaries of the earlier outputs (from t = 0)
  in grey;
* ``DIR/crawl.gif``: the same picture at every output where b was written
  (the FE solver has no b before its first step).

The colour range is that of b over all frames, so the frames compare. Only
pyvista (VTK) and, for the GIF, imageio are needed; no DOLFINx.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .errors import FemCellError, SceneError
from .io import iter_pvd

__all__ = ["Frame", "load_frames", "render_run", "require_pyvista", "check_import_order"]

log = logging.getLogger(__name__)

#: Grid lines are drawn when the grid has at most this many cells across; beyond that they fill the picture.
MAX_GRID_LINES = 120
#: Width of the grid in the pictures, pixels (the height follows its aspect ratio).
GRID_WIDTH = 900
#: Margins around the grid (left, right, bottom, top), pixels: axis labels, colour bar, title.
MARGINS = (110, 190, 90, 60)


class Frame(NamedTuple):
    """What one picture shows.

    Attributes
    ----------
    t : float
        Time of the output.
    cells : pyvista.UnstructuredGrid
        The cell (FE mesh, or the grid cut to ``psi < 0``) with point data ``b``.
    grid : pyvista.ImageData
        The level-set grid at that output (it moves with ``grid.follow``).
    boundary : pyvista.UnstructuredGrid
        The boundary polygon (line segments).
    index : int
        Index of the output in ``boundary.pvd``.
    """

    t: float
    cells: Any
    grid: Any
    boundary: Any
    index: int


def require_pyvista(gif: bool = False):
    """Import pyvista (and check imageio for GIFs), or raise one clear :class:`FemCellError`."""
    try:
        import pyvista
    except ImportError as exc:
        raise FemCellError(f"drawing a run needs pyvista ({exc}); install the demo extra: "
                           "pip install -e '.[demo]'") from None
    if gif:
        try:
            import imageio  # noqa: F401  (pyvista's GIF writer)
        except ImportError as exc:
            raise FemCellError(f"crawl.gif needs imageio ({exc}); install the demo extra: "
                               "pip install -e '.[demo]'") from None
    return pyvista


def check_import_order(modules: list[str] | None = None) -> None:
    """Refuse to render when DOLFINx was imported before VTK: VTK would abort the process (std::regex).

    ``modules``: module names in import order (default: ``sys.modules``, which keeps that order).
    """
    names = list(sys.modules) if modules is None else list(modules)
    if "dolfinx" in names and "vtkmodules.vtkCommonCore" in names \
            and names.index("dolfinx") < names.index("vtkmodules.vtkCommonCore"):
        raise FemCellError("this process imported DOLFINx before VTK, and VTK aborts when it draws then; "
                           "import fem_cell.fe (or pyvista) before dolfinx, or run `fem-cell view DIR` on its own")


def _series(pvd: Path) -> list[tuple[float, Path]]:
    return list(iter_pvd(pvd)) if pvd.is_file() else []


def _nearest(entries: list[tuple[float, Path]], t: float) -> int:
    """Index of the entry whose time is closest to ``t`` (the series of one output share its time)."""
    return int(np.argmin([abs(s - t) for s, _ in entries]))


def load_frames(run_dir: str | Path) -> tuple[list[Frame], list[Any]]:
    """Read the outputs of a run folder: one :class:`Frame` per output that has b, and every boundary.

    Returns
    -------
    frames : list of Frame
    boundaries : list of pyvista.UnstructuredGrid
        The boundary at every output (``boundary.pvd``; ``Frame.index`` points into it).

    Raises
    ------
    SceneError
        When ``run_dir`` has no boundary series or no field series (a run
        with ``output.fields = false``).
    """
    pv = require_pyvista()
    run_dir = Path(run_dir)
    fields = run_dir / "fields"
    boundary = _series(run_dir / "boundary.pvd")
    fe_b, fd = _series(fields / "fe_b.pvd"), _series(fields / "fd.pvd")
    if not boundary or not (fe_b or fd):
        raise SceneError(f"{run_dir}: no run outputs to draw (need boundary.pvd and fields/fe_b.pvd or "
                         f"fields/fd.pvd, written by `fem-cell run` with output.fields = true)")
    boundaries = [pv.read(f) for _, f in boundary]
    frames = []
    if fe_b:
        psi = _series(fields / "fe_psi.pvd")
        if not psi:
            raise SceneError(f"{run_dir}: fields/fe_psi.pvd (the level-set grid) is missing")
        for t, f in fe_b:
            k = _nearest(boundary, t)
            frames.append(Frame(t, pv.read(f), pv.read(psi[_nearest(psi, t)][1]), boundaries[k], k))
    else:
        for t, f in fd:
            img = pv.read(f)
            k = _nearest(boundary, t)
            cells = img.clip_scalar(scalars="psi", value=0.0, invert=True)  # keeps psi <= 0, cut at psi = 0
            cells.set_active_scalars("b")
            frames.append(Frame(t, cells, img, boundaries[k], k))
    return frames, boundaries


def _title(run_dir: Path) -> str:
    """``shape (method, P1/P2...)`` from summary.json, or the folder name."""
    try:
        s = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return run_dir.name
    scene = s.get("scene") or {}
    method = s.get("method", "")
    src = (scene.get("shape") or {}).get("kind") or run_dir.name
    if method == "fe":
        fe = (scene.get("method") or {}).get("fe") or {}
        method += f", P{fe.get('degree', 1)}" + (" curved" if fe.get("curved") else "")
    return f"{src} ({method})" if method else src


def _layer(actor: Any, level: int) -> Any:
    """Lift an actor by ``level`` steps towards the camera: what lies on top in the flat picture."""
    actor.position = (0.0, 0.0, 0.01 * level)
    return actor


def _grid_lines(grid) -> Any | None:
    nx, ny, _ = grid.dimensions
    if max(nx, ny) - 1 > MAX_GRID_LINES:
        return None
    return grid.extract_all_edges()


class _Scene:
    """A plotter with the actors of one frame, updated in place from frame to frame (camera fixed)."""

    def __init__(self, pv, frames: list[Frame], boundaries: list[Any], title: str):
        self.pv = pv
        self.boundaries = boundaries
        b = np.concatenate([np.asarray(f.cells.point_data["b"]) for f in frames])
        lo, hi = float(b.min()), float(b.max())
        self.clim = (lo, hi if hi > lo else lo + 1e-12)
        g = frames[-1].grid
        x0, x1, y0, y1 = g.bounds[:4]
        for f in frames:  # the union of the grids (it moves when it follows the cell)
            bx = f.grid.bounds
            x0, x1, y0, y1 = min(x0, bx[0]), max(x1, bx[1]), min(y0, bx[2]), max(y1, bx[3])
        # pixels: the grid spans GRID_WIDTH, with margins for the axis labels, the title and the colour bar
        left, right, bottom, top = MARGINS
        gw, gh = x1 - x0, max(y1 - y0, 1e-12)
        grid_h = int(round(GRID_WIDTH * gh / gw))
        self.size = (left + GRID_WIDTH + right, bottom + grid_h + top)
        scale = gw / GRID_WIDTH  # world units per pixel
        W, H = self.size
        focal = (0.5 * (x0 + x1) + (0.5 * W - left - 0.5 * GRID_WIDTH) * scale,
                 0.5 * (y0 + y1) + (0.5 * H - bottom - 0.5 * grid_h) * scale, 0.0)
        p = self.p = pv.Plotter(off_screen=True, window_size=list(self.size))
        p.set_background("white")
        self.title = title
        f0 = frames[0]
        self.grid_mesh = f0.grid.outline()
        self.lines_mesh = _grid_lines(f0.grid)
        self.cells_mesh = f0.cells.copy()
        self.boundary_mesh = f0.boundary.copy()
        if self.lines_mesh is not None:
            _layer(p.add_mesh(self.lines_mesh, color=(0.82, 0.82, 0.82), line_width=0.6), -3)
        _layer(p.add_mesh(self.grid_mesh, color="black", line_width=2.0), 2)
        # The element edges apart: for P2 (VTK Lagrange triangles) show_edges would draw the render's
        # subdivision; the edges through the mid-edge nodes are the element's (curved) sides.
        self.edges_mesh = f0.cells.extract_all_edges()
        p.add_mesh(self.cells_mesh, scalars="b", cmap="viridis", clim=self.clim,
                   scalar_bar_args=dict(title="b", vertical=True, position_x=1.0 - 160 / W, position_y=0.15,
                                        width=50 / W, height=0.7, title_font_size=22, label_font_size=18,
                                        fmt="%.4g", color="black"))
        _layer(p.add_mesh(self.edges_mesh, color=(0.2, 0.2, 0.2), line_width=0.5, opacity=0.6), 1)
        _layer(p.add_mesh(self.boundary_mesh, color="black", line_width=2.5), 2)
        self.text = self._label("", (left, H - 0.6 * top), 14, "left", "center")
        self._axes(x0, x1, y0, y1, focal, scale)
        p.enable_parallel_projection()
        p.camera.focal_point = focal
        p.camera.position = (focal[0], focal[1], 1.0)
        p.camera.up = (0.0, 1.0, 0.0)
        p.camera.parallel_scale = 0.5 * H * scale
        p.camera.clipping_range = (0.1, 10.0)
        self.trail: list[Any] = []

    def _label(self, text: str, xy: tuple[float, float], size: int, h: str = "center", v: str = "center"):
        """A text at pixel ``xy`` with the given justification (``left``/``center``/``right``, ``bottom``/...)."""
        actor = self.p.add_text(text, position=(float(xy[0]), float(xy[1])), font_size=size, color="black")
        prop = actor.GetTextProperty()
        vtk_name = {"left": "Left", "right": "Right", "bottom": "Bottom", "top": "Top", "center": "Centered"}
        getattr(prop, f"SetJustificationTo{vtk_name[h]}")()
        getattr(prop, f"SetVerticalJustificationTo{vtk_name[v]}")()
        return actor

    def _axes(self, x0: float, x1: float, y0: float, y1: float, focal, scale: float) -> None:
        """Ticks and labels on the bottom and left edges of the grid (matplotlib's tick positions)."""
        from matplotlib.ticker import MaxNLocator

        W, H = self.size
        px = lambda x: 0.5 * W + (x - focal[0]) / scale  # noqa: E731
        py = lambda y: 0.5 * H + (y - focal[1]) / scale  # noqa: E731
        tick = 10 * scale
        segs = []
        for x in MaxNLocator(nbins=8, steps=[1, 2, 2.5, 5, 10]).tick_values(x0, x1):
            if x0 - 1e-9 <= x <= x1 + 1e-9:
                segs.append([(x, y0, 0), (x, y0 - tick, 0)])
                self._label(f"{x:g}", (px(x), py(y0) - 16), 12, "center", "top")
        for y in MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]).tick_values(y0, y1):
            if y0 - 1e-9 <= y <= y1 + 1e-9:
                segs.append([(x0, y, 0), (x0 - tick, y, 0)])
                self._label(f"{y:g}", (px(x0) - 16, py(y)), 12, "right", "center")
        self._label("x", (px(0.5 * (x0 + x1)), py(y0) - 44), 14, "center", "top")
        self._label("y", (px(x0) - 80, py(0.5 * (y0 + y1))), 14, "right", "center")
        pts = np.array(segs, dtype=float).reshape(-1, 3)
        lines = np.c_[np.full(len(segs), 2), np.arange(0, 2 * len(segs)).reshape(-1, 2)].ravel()
        self.p.add_mesh(self.pv.PolyData(pts, lines=lines), color="black", line_width=2.0)

    def show(self, frames: list[Frame], k: int) -> None:
        """Update the actors to frame ``k`` (the boundaries of the outputs before it drawn in grey)."""
        f = frames[k]
        self.cells_mesh.copy_from(f.cells)
        self.edges_mesh.copy_from(f.cells.extract_all_edges())
        self.boundary_mesh.copy_from(f.boundary)
        self.grid_mesh.copy_from(f.grid.outline())
        if self.lines_mesh is not None:
            lines = _grid_lines(f.grid)
            if lines is not None:
                self.lines_mesh.copy_from(lines)
        for j in range(len(self.trail), f.index):
            self.trail.append(_layer(self.p.add_mesh(self.boundaries[j], color=(0.5, 0.5, 0.5),
                                                     line_width=1.2), -2))
        nx, ny, _ = f.grid.dimensions
        h = f.grid.spacing[0]
        self.text.SetInput(f"{self.title}    level-set grid {nx - 1} x {ny - 1}, h = {h:.4g}    t = {f.t:.4f}")

    def close(self) -> None:
        self.p.close()


def render_run(run_dir: str | Path, png: bool = True, gif: bool = True, fps: float = 4.0) -> dict[str, Path]:
    """Draw ``run_dir/cell.png`` (last output) and ``run_dir/crawl.gif`` (every output with b).

    Parameters
    ----------
    run_dir : path
        The ``--out`` folder of ``fem-cell run``.
    png, gif : bool
        Which pictures to write.
    fps : float
        Frames per second of the GIF.

    Returns
    -------
    dict
        ``{"png": path, "gif": path}`` of the files written.
    """
    pv = require_pyvista(gif=gif)
    from vtkmodules.vtkCommonCore import vtkLogger

    check_import_order()
    run_dir = Path(run_dir)
    frames, boundaries = load_frames(run_dir)
    # Without a display VTK tries X first and warns before it renders off-screen (EGL) as asked.
    verbosity = vtkLogger.GetCurrentVerbosityCutoff()
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
    scene = _Scene(pv, frames, boundaries, _title(run_dir))
    out: dict[str, Path] = {}
    try:
        if gif:
            out["gif"] = run_dir / "crawl.gif"
            scene.p.open_gif(str(out["gif"]), fps=fps)
            for k in range(len(frames)):
                scene.show(frames, k)
                scene.p.write_frame()
        if png:
            scene.show(frames, len(frames) - 1)
            out["png"] = run_dir / "cell.png"
            scene.p.screenshot(str(out["png"]))
    finally:
        scene.close()
        vtkLogger.SetStderrVerbosity(verbosity)
    log.info("view: %s", ", ".join(str(p) for p in out.values()))
    return out
