"""The exact solutions used to verify the FE solver are themselves right."""

from __future__ import annotations

import numpy as np
import pytest

from fem_cell.fe.exact import ShrinkingDisk, radial_steady


def test_shrinking_disk_solves_the_pde():
    """b_t = Laplacian(b^2/2) - gamma b, radially: (u_rr + u_r / r) with u = b^2/2, by central differences."""
    d = ShrinkingDisk()
    r = np.linspace(0.05, 0.5, 10)
    for t in (0.3, 0.4, 0.5):
        e = 1e-4
        bt = (d.b(r, t + e) - d.b(r, t - e)) / (2 * e)
        u = lambda rr: 0.5 * d.b(rr, t) ** 2  # noqa: E731
        lap = (u(r + e) - 2 * u(r) + u(r - e)) / e**2 + (u(r + e) - u(r - e)) / (2 * e) / r
        res = bt - lap + d.gamma * d.b(r, t)
        assert np.abs(res).max() < 1e-6 * np.abs(bt).max(), res


def test_shrinking_disk_circle_and_gradient():
    d = ShrinkingDisk()
    for t in (0.3, 0.5):
        R = d.R(t)
        assert d.b(R, t) == pytest.approx(d.b0, rel=1e-12)
        e = 1e-6
        assert (d.b(R - e, t) - d.b(R + e, t)) / (2 * e) == pytest.approx(d.grad_b(t), rel=1e-8)
    with pytest.raises(ValueError, match="vanished"):
        d.R(2.0)


@pytest.mark.parametrize("f", [1.0, 2.0])
def test_radial_steady_solves_the_ode(f):
    ref = radial_steady(0.5, 20.0, 1.0, f)
    r = np.linspace(0.05, 0.45, 9)
    e = 1e-4
    u = lambda rr: 0.5 * ref.b(rr) ** 2  # noqa: E731
    lap = (u(r + e) - 2 * u(r) + u(r - e)) / e**2 + (u(r + e) - u(r - e)) / (2 * e) / r
    assert np.abs(f * lap - ref.b(r)).max() < 1e-5 * 20
    assert ref.b(0.5) == pytest.approx(20.0, rel=1e-12)
    e2 = 1e-6
    assert (ref.b(0.5) - ref.b(0.5 - e2)) / e2 == pytest.approx(ref.grad_b, rel=1e-4)
