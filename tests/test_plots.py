"""fem_cell.plots: the positions panel draws the cell's path in the frame it needs."""

from __future__ import annotations

import numpy as np

from fem_cell.plots import _plt, path_extent, plot_positions, plot_run


def _circle(xc: float, r: float = 0.5, n: int = 64) -> np.ndarray:
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[xc + r * np.cos(th), r * np.sin(th)]


def test_path_extent_holds_every_boundary_with_its_margin():
    bounds = [(0.0, _circle(0.0)), (1.0, _circle(3.0, 0.3))]
    x0, x1, y0, y1 = path_extent(bounds, margin=0.05)
    # the union's box is [-0.5, 3.3] x [-0.5, 0.5]; its larger side 3.8 gives a pad of 0.19
    np.testing.assert_allclose([x0, x1, y0, y1], [-0.69, 3.49, -0.69, 0.69], atol=1e-12)


def test_a_cell_that_leaves_its_starting_window_stays_in_the_picture():
    # a grid that follows the cell: by t = 2 the cell is far outside the 4 x 4 starting window [-2, 2]^2
    bounds = [(t, _circle(4.0 * t)) for t in (0.0, 0.5, 1.0, 1.5, 2.0)]
    plt = _plt()
    fig, ax = plt.subplots()
    plot_positions(ax, bounds, extent=None, track=(np.linspace(0, 8, 9), np.zeros(9)))
    (xa, xb), (ya, yb) = ax.get_xlim(), ax.get_ylim()
    pts = np.vstack([p for _, p in bounds])
    assert xa <= pts[:, 0].min() and pts[:, 0].max() <= xb
    assert ya <= pts[:, 1].min() and pts[:, 1].max() <= yb
    plt.close(fig)


def test_plot_run_writes_the_png_with_the_centroid_track(tmp_path):
    t = np.linspace(0, 1, 11)
    diag = {"t": t, "area": np.full_like(t, 0.78), "perimeter": np.full_like(t, 3.1), "xc": 3 * t,
            "yc": 0 * t, "vx": np.full_like(t, 3.0), "vy": 0 * t}
    png = plot_run(tmp_path, diag, [(0.0, _circle(0.0)), (1.0, _circle(3.0))])
    assert png.exists() and png.stat().st_size > 10_000
