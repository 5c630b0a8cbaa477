"""Closest-point extension of boundary values to the grid: exact for values linear (``"linear"``) or cubic
(``"cubic"``) along the boundary polygon and constant along normals; on a circle, second order (linear, with
the predicted amplitude loss of a ``cos`` value) or third order (cubic, no such loss) along the boundary, and
second order when the boundary is the contour of psi."""

from __future__ import annotations

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.levelset import Grid, extend_from_boundary, zero_contours
from fem_cell.levelset.exact import circle_distance
from fem_cell.levelset.extension import closest_point_values

from conftest import table_bound

HS = [0.1, 0.05, 0.025, 0.0125]
C0 = (0.0137, -0.0071)


def observed_rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def f(theta):
    return np.cos(theta) + 0.5 * np.sin(2 * theta)


def test_square_exact():
    """Values linear along each side of a square extend exactly (constant along the side's normal)."""
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    v = np.array([0.0, 1.0, 3.0, 2.0])
    q = np.array([[0.25, -0.3], [1.4, 0.5], [0.5, 1.2], [-0.1, 0.75], [0.5, 0.1]])
    # closest points: (0.25, 0) on side 0-1, (1, 0.5) on 1-2, (0.5, 1) on 2-3, (0, 0.75) on 3-0, (0.5, 0) on 0-1
    exact = [0.25, 2.0, 2.5, 1.5, 0.5]
    assert np.allclose(closest_point_values(q, sq, v, "linear"), exact, rtol=0, atol=1e-14)


def test_cubic_exact_for_a_cubic_in_chord_length():
    """Values that are a cubic of the cumulative chord length along an open stretch of an uneven polygon are
    read exactly at the foot points (queries off the edges along their normals, away from the wrap-around)."""
    rng = np.random.default_rng(3)
    th = np.sort(rng.uniform(0.0, 2 * np.pi, 60))
    P = np.column_stack([np.cos(th), 0.6 * np.sin(th)])
    tau = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    g = lambda x: 0.3 - 1.2 * x + 0.7 * x**2 - 0.25 * x**3  # noqa: E731
    q, exact = [], []
    for k in range(5, 50, 3):  # edges k -> k+1 with both outer neighbours inside the polynomial stretch
        e = P[k + 1] - P[k]
        u = rng.uniform(0.2, 0.8)
        nrm = np.array([e[1], -e[0]]) / np.hypot(*e)  # outward for this counter-clockwise polygon
        q.append(P[k] + u * e + 1e-3 * nrm)
        exact.append(g(tau[k] + u * np.hypot(*e)))
    got = closest_point_values(np.array(q), P, g(tau), "cubic")
    assert np.allclose(got, exact, rtol=0, atol=1e-12), np.abs(got - np.array(exact)).max()


@pytest.mark.parametrize("interpolation, order", [("linear", 2.0), ("cubic", 3.0)])
def test_order_along_a_circle_and_the_amplitude_loss(interpolation, order):
    """Vertices on a circle, the value ``cos(theta)``, queries on the circle: the value's error is second
    (linear) or third (cubic) order in the vertex spacing. The linear rule shrinks the ``cos`` by
    ``dtheta^2 / 12`` on average (the mean of ``t (1 - t) / 2``, ``t`` the fraction along an edge), so the
    projection of the error on ``cos`` is ``-dtheta^2 / 24``: what slows a crawling cell. The cubic has no
    such loss at second order."""
    R = 0.4
    a = np.random.default_rng(1).uniform(0.0, 2 * np.pi, 4000)
    q = np.column_stack([R * np.cos(a), R * np.sin(a)])
    Ns = [25, 50, 100, 200]
    errs, bias = [], []
    for N in Ns:
        th = np.linspace(0.0, 2 * np.pi, N, endpoint=False) + 0.1
        e = closest_point_values(q, np.column_stack([R * np.cos(th), R * np.sin(th)]), np.cos(th), interpolation) \
            - np.cos(a)
        errs.append(float(np.abs(e).max()))
        bias.append(float(np.mean(e * np.cos(a))))
    rate = -observed_rate(Ns, errs)
    assert rate >= order - 0.2, f"{interpolation}: observed rate {rate:.2f}; errors {errs}"
    predicted = np.array([-(2 * np.pi / N) ** 2 / 24 for N in Ns])
    if interpolation == "linear":
        # the predicted loss to its O(dtheta^4) remainder (measured: 1.3 % at N = 25, 1 % at 200)
        assert np.allclose(bias, predicted, rtol=0.05), (bias, predicted)
    else:
        # measured 1.2 % of the linear loss at N = 25, 2e-4 at N = 200 (fourth order)
        assert np.all(np.abs(bias) < 0.02 * np.abs(predicted)), (bias, predicted)


@pytest.mark.parametrize("interpolation, table", [
    ("linear", (7.437e-2, 2.211e-2, 5.795e-3, 1.501e-3)),
    ("cubic", (8.559e-2, 2.240e-2, 5.824e-3, 1.501e-3)),
])
def test_circle_band_second_order(interpolation, table):
    errs = []
    for h in HS:
        g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
        X, Y = g.mesh()
        psi = circle_distance(X, Y, C0, 0.5)
        (p,) = zero_contours(psi, g)  # the boundary as the FE solver sees it
        vals = f(np.arctan2(p[:, 1] - C0[1], p[:, 0] - C0[0]))
        V = extend_from_boundary(g, psi, p, vals, band=3, interpolation=interpolation)
        band = np.abs(psi) <= 3 * h
        assert np.all(V[~band] == 0.0)
        errs.append(float(np.max(np.abs(V - f(np.arctan2(Y - C0[1], X - C0[0])))[band])))
    rate = observed_rate(HS, errs)
    # measured 1.88 (linear), 1.94 (cubic): the marching-squares vertices are O(h^2) off the circle, and a
    # node off the boundary projects onto the chord O(d h) away from its foot on the circle, for either rule
    assert rate >= 2.0 - 0.2, f"extension: observed rate {rate:.2f}; errors {errs}"
    # the finest level against the fitted model of the measured table (this test's levels at h = 0.1 ... 0.0125)
    bound = table_bound(HS, table, HS[-1])
    assert errs[-1] < bound, f"extension: finest error {errs[-1]:.2e}, bound {bound:.2e}"


def test_several_polygons_and_whole_grid():
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.05)
    X, Y = g.mesh()
    psi = np.minimum(circle_distance(X, Y, (-0.5, 0), 0.3), circle_distance(X, Y, (0.5, 0), 0.3))
    a, b = zero_contours(psi, g)
    V = extend_from_boundary(g, psi, [a, b], [np.full(len(a), 1.0), np.full(len(b), 2.0)])
    # each node takes the value of the nearer circle (the grid's middle column, equidistant, left out); the
    # cubic's four weights sum to 1 to round-off
    left, right = (1.0, 2.0) if a[:, 0].mean() < 0 else (2.0, 1.0)
    assert np.allclose(V[X < -0.05], left, rtol=0, atol=1e-14)
    assert np.allclose(V[X > 0.05], right, rtol=0, atol=1e-14)


def test_bad_input():
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.1)
    psi = np.ones(g.shape)
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    with pytest.raises(ValueError, match="values"):
        extend_from_boundary(g, psi, sq, np.zeros(3))
    with pytest.raises(ValueError, match="band"):
        extend_from_boundary(g, psi, sq, np.zeros(4), band=-1)
    with pytest.raises(ValueError, match="psi"):
        extend_from_boundary(g, psi[:-1], sq, np.zeros(4))
    with pytest.raises(ValueError, match="non-finite"):
        extend_from_boundary(g, psi, sq, np.array([0, 1, np.nan, 0]))
    with pytest.raises(ValueError, match="interpolation must be one of"):
        extend_from_boundary(g, psi, sq, np.zeros(4), interpolation="quadratic")


def _brute_force(q, polys, vals, interpolation="linear"):
    """The closest-point rule by brute force: nearest vertex over all of them (numpy argmin), then the nearer
    of its two edges, the value linear along it, or the Lagrange cubic in chord length through the edge's
    vertices and their outer neighbours."""
    pts = np.concatenate(polys)
    v = np.concatenate(vals)
    idx = [np.arange(len(p)) for p in polys]
    off = np.cumsum([0] + [len(p) for p in polys])[:-1]
    prv = np.concatenate([o + (i - 1) % len(i) for o, i in zip(off, idx)])
    nxt = np.concatenate([o + (i + 1) % len(i) for o, i in zip(off, idx)])
    k = np.argmin(((q[:, None, :] - pts[None, :, :]) ** 2).sum(-1), axis=1)
    best_d, best_v = np.full(len(q), np.inf), v[k]
    ea, eb, eu = k.copy(), k.copy(), np.zeros(len(q))
    for side, other in enumerate((prv[k], nxt[k])):
        e = pts[other] - pts[k]
        t = np.clip(((q - pts[k]) * e).sum(1) / (e * e).sum(1), 0.0, 1.0)
        d = ((pts[k] + t[:, None] * e - q) ** 2).sum(1)
        val = (1.0 - t) * v[k] + t * v[other]
        better = d < best_d
        best_v = np.where(better, val, best_v)
        best_d = np.minimum(d, best_d)
        ea = np.where(better, other if side == 0 else k, ea)
        eb = np.where(better, k if side == 0 else other, eb)
        eu = np.where(better, 1.0 - t if side == 0 else t, eu)
    if interpolation == "linear":
        return best_v
    nodes = [prv[ea], ea, eb, nxt[eb]]
    length = lambda i, j: np.hypot(*(pts[j] - pts[i]).T)  # noqa: E731
    l0, l1, l2 = length(nodes[0], ea), length(ea, eb), length(eb, nodes[3])
    tau = [-l0, 0.0 * l1, l1, l1 + l2]
    x = eu * l1
    out = np.zeros(len(q))
    for a in range(4):
        w = np.ones(len(q))
        for b in range(4):
            if b != a:
                w *= (x - tau[b]) / (tau[a] - tau[b])
        out += w * v[nodes[a]]
    return out


@pytest.mark.parametrize("seed", range(6))
def test_closest_point_search_equals_brute_force(seed):
    """The x-sorted nearest-vertex sweep returns the brute-force values: random star-shaped polygons (one or
    two, 7 to 400 vertices, uneven spacing), random queries in and around them, and the grid nodes of a band
    (the stepper's queries, in grid order). Exact ties between equidistant vertices have probability 0 here."""
    rng = np.random.default_rng(seed)
    polys, vals = [], []
    for c in range(1 + seed % 2):
        n = int(rng.integers(7, 400))
        th = np.sort(rng.uniform(0, 2 * np.pi, n))
        r = 0.4 * (1.0 + 0.3 * np.sin(3 * th + rng.uniform(0, 6))) * rng.uniform(0.8, 1.2)
        polys.append(np.column_stack([r * np.cos(th) + 1.2 * c, r * np.sin(th)]))
        vals.append(rng.normal(size=n))
    q = rng.uniform(-1.0, 2.0, size=(2000, 2))
    g = Grid.from_extent((-1.0, 2.2, -1.0, 1.0), 0.04)
    X, Y = g.mesh()
    near = np.abs(np.hypot(X, Y) - 0.4) < 0.3
    q = np.concatenate([q, np.column_stack([X[near], Y[near]])])
    args = (polys if len(polys) > 1 else polys[0], vals if len(vals) > 1 else vals[0])
    assert np.array_equal(closest_point_values(q, *args, "linear"), _brute_force(q, polys, vals))
    # the cubic: the same edge and fraction, the weights in another order of operations
    ref = _brute_force(q, polys, vals, "cubic")
    assert np.allclose(closest_point_values(q, *args), ref, rtol=0, atol=1e-11 * np.abs(ref).max())


def _x_sweep_reference(q, pts, vals):
    """The nearest-vertex sweep as first written (x-sorted vertices only), in plain Python: the code the
    compiled search replaced, kept as the reference for its tie rule. Returns the values and the number of
    queries with an exact tie between nearest vertices."""
    n = len(pts)
    prv, nxt = (np.arange(n) - 1) % n, (np.arange(n) + 1) % n
    order = np.argsort(pts[:, 0], kind="stable")
    xs, ys = pts[order, 0], pts[order, 1]
    out, k, ties = np.empty(len(q)), 0, 0
    for i, (qx, qy) in enumerate(q):
        d_all = (pts[:, 0] - qx) ** 2 + (pts[:, 1] - qy) ** 2
        ties += int(np.sum(d_all == d_all.min()) > 1)
        j0 = int(np.searchsorted(xs, qx))
        best, jb = (pts[k, 0] - qx) ** 2 + (pts[k, 1] - qy) ** 2, -1
        for rng_ in (range(j0, n), range(j0 - 1, -1, -1)):
            for j in rng_:
                dx = xs[j] - qx
                if dx * dx > best:
                    break
                dy = ys[j] - qy
                if dx * dx + dy * dy < best:
                    best, jb = dx * dx + dy * dy, j
        if jb >= 0:
            k = int(order[jb])
        best_d, best_v = np.inf, vals[k]
        for other in (prv[k], nxt[k]):
            ex, ey = pts[other] - pts[k]
            t = min(max(((qx - pts[k, 0]) * ex + (qy - pts[k, 1]) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
            d = (pts[k, 0] + t * ex - qx) ** 2 + (pts[k, 1] + t * ey - qy) ** 2
            if d < best_d:
                best_d, best_v = d, (1.0 - t) * vals[k] + t * vals[other]
        out[i] = best_v
    return out, ties


@pytest.mark.parametrize("shape", ["square", "octagon", "rectangle"])
def test_search_keeps_the_x_sweeps_choice_on_ties(shape):
    """The compiled search (x- or y-sorted sweep, whichever slab is thinner) returns the values of the x-sorted
    sweep it replaced, bitwise, also where nearest vertices tie exactly (polygons with vertices on a grid of
    spacing 1/8 or symmetric, queried at the nodes of the grid shifted by half a spacing, in grid order, the
    band kernel's node order included: beside a side two neighbouring vertices tie)."""
    from fem_cell.levelset.extension import closest_on_nodes

    if shape == "octagon":
        pts = np.array([[2, 0], [1, 1], [0, 2], [-1, 1], [-2, 0], [-1, -1], [0, -2], [1, -1]], float) / 4
    else:  # 1 x 1 or 1.5 x 0.75, a vertex every 1/8
        a, b = (8, 8) if shape == "square" else (12, 6)
        s, t = np.arange(a) / 8, np.arange(b) / 8
        pts = np.concatenate([np.c_[s, 0 * s], np.c_[0 * t + a / 8, t], np.c_[a / 8 - s, 0 * s + b / 8],
                              np.c_[0 * t, b / 8 - t]]) - 0.5
    vals = np.random.default_rng(5).normal(size=len(pts))
    h, x0, y0 = 1 / 8, -1.0 - 1 / 16, -1.0 - 1 / 16
    mask = np.ones((17, 17), dtype=bool)
    mask[::3, 1::2] = False  # gaps in the node sequence: the sweep's start vertex jumps
    ii, jj = np.nonzero(mask)
    q = np.column_stack([x0 + ii * h, y0 + jj * h])
    ref, ties = _x_sweep_reference(q, pts, vals)
    assert ties > 20, f"only {ties} exact ties: the case does not test the tie rule"
    assert np.array_equal(closest_point_values(q, pts, vals, "linear"), ref)
    out = closest_on_nodes(mask, x0, y0, h, pts, vals, np.full(mask.shape, -7.0), "linear")
    assert np.array_equal(out[ii, jj], ref) and np.all(out[~mask] == -7.0)
    # the cubic read-out: the same vertex and edge, so the node kernel equals the query kernel bitwise
    cub = closest_point_values(q, pts, vals)
    out = closest_on_nodes(mask, x0, y0, h, pts, vals, np.full(mask.shape, -7.0))
    assert np.array_equal(out[ii, jj], cub)
