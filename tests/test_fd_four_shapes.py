"""The paper's claim, by its own method: the four seed shapes approach one traveling domain.

The scenes of ``demos/scenes`` at h = 1/15 (half the paper's resolution, 12500 steps of
h^2/(5 b0) to the paper's t = 0.5556). Measured (this test with -s; docs/fd_reference.md has the
h = 1/30 table): the final sub-cell areas 0.5022-0.5086, contour perimeters 2.514-2.530 and mean
velocities over the last 1250 steps 3.628-3.680 differ by at most 1.4 % from the circle's (1.8 % at
h = 1/30, where the petal is the slowest to settle); asserted: 2.5 %. The starting shapes differ
by up to 80 % (areas 0.79, 0.88, about 1.0 and 1.4).
"""

from pathlib import Path

import fem_cell  # noqa: F401
import pytest

from fem_cell.fd import make_stepper
from fem_cell.scene import load_scene

SCENES = Path(__file__).resolve().parent.parent / "demos" / "scenes"


def final_state(shape: str) -> dict[str, float]:
    scene = load_scene(SCENES / f"{shape}.toml", ["method.name='fd'", "grid.h=0.06666666666666667"])
    st = make_stepper(scene)
    n = int(round(scene.T / st.suggested_dt()))
    dt = scene.T / n
    for _ in range(n - 1250):
        st.advance(dt)
    t0, x0 = st.t, st.diagnostics()["xa"]
    for _ in range(1250):
        st.advance(dt)
    d = st.diagnostics()
    return {"area": d["area_subcell"], "perimeter": d["perimeter_contour"], "vx": (d["xa"] - x0) / (st.t - t0)}


@pytest.fixture(scope="module")
def circle() -> dict[str, float]:
    return final_state("circle")


def test_circle_travels_in_x_at_the_papers_scale(circle):
    print({k: round(v, 4) for k, v in circle.items()})
    assert 3.0 < circle["vx"] < 4.5 and 0.4 < circle["area"] < 0.6


# one test per shape, so that the four runs spread over the test workers
@pytest.mark.parametrize("shape", ["ellipse", "peanut", "petal"])
def test_shape_approaches_the_circles_traveling_domain(shape, circle):
    r = final_state(shape)
    print(shape, {k: round(v, 4) for k, v in r.items()})
    for k in ("area", "perimeter", "vx"):
        assert r[k] == pytest.approx(circle[k], rel=0.025), f"{shape}: {k} = {r[k]:.4f}, circle {circle[k]:.4f}"
