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


def test_four_shapes_approach_one_traveling_domain():
    res = {s: final_state(s) for s in ("circle", "ellipse", "peanut", "petal")}
    print({s: {k: round(v, 4) for k, v in r.items()} for s, r in res.items()})
    ref = res["circle"]
    for s, r in res.items():
        for k in ("area", "perimeter", "vx"):
            assert r[k] == pytest.approx(ref[k], rel=0.025), f"{s}: {k} = {r[k]:.4f}, circle {ref[k]:.4f}"
    assert 3.0 < ref["vx"] < 4.5 and 0.4 < ref["area"] < 0.6  # it travels in +x at the paper's scale
