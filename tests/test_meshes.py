"""The gmsh geometries of meshes/: the seed shapes against fem_cell.shapes, their parameters, bad input.

The seed-shape files are checked independently of fem_cell's sampling: the
area ``1/2 oint (x y' - y x') dt`` and the length ``oint |r'| dt`` of gmsh's own
curves (``gmsh.model.getValue`` / ``getDerivative``, Gauss-Legendre on 1024
pieces of each curve's parameter, aligned with a spline's knots at ``t = i/N``)
against the same integrals of the parametric curve of
:func:`fem_cell.shapes.parametric` (periodic trapezoid rule with spectral
derivatives: exact to rounding).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fem_cell.errors import GeoFileError
from fem_cell.gmsh_geo import geo_boundary, geo_parameters, open_geo
from fem_cell.shapes import parametric, polygon_area

from conftest import MESHES, table_bound

#: seed shape -> (file, centre in the .geo's defaults = the scene's default centre)
SEEDS = {"circle": ("circle.geo", (0.0, 0.0)), "ellipse": ("ellipse.geo", (0.0, 0.0)),
         "peanut": ("peanut.geo", (1.5, 1.5)), "petal": ("petal.geo", (1.5, 1.5))}


def parametric_area_length(kind: str, m: int = 4096) -> tuple[float, float]:
    """Area and length of the seed curve: trapezoid rule in u, derivative by FFT (both spectral)."""
    u = 2 * np.pi * np.arange(m) / m
    r = parametric(kind)(u)
    k = np.fft.fftfreq(m, 1.0 / m)
    d = np.real(np.fft.ifft(1j * k[:, None] * np.fft.fft(r, axis=0), axis=0))
    area = 0.5 * np.mean(r[:, 0] * d[:, 1] - r[:, 1] * d[:, 0]) * 2 * np.pi
    return float(area), float(np.mean(np.hypot(d[:, 0], d[:, 1])) * 2 * np.pi)


def gmsh_area_length(path, pieces: int = 1024, **params) -> tuple[float, float]:
    """Area and length of the boundary curves of a .geo file's surface, from gmsh's curve points.

    On each of ``pieces`` equal parameter intervals per curve: the points at 6 Gauss-Legendre nodes, the
    tangent by differentiating their degree-5 interpolant (exact on a spline's cubic pieces; gmsh's own
    ``getDerivative`` is a finite difference, 2e-9 off on a circle).
    """
    g6, w6 = np.polynomial.legendre.leggauss(6)
    powers = np.arange(6)
    V = g6[:, None] ** powers
    dV = np.where(powers > 0, powers * g6[:, None] ** np.maximum(powers - 1, 0), 0.0)
    D = dV @ np.linalg.inv(V)  # values at the nodes -> derivative of the interpolant there, on [-1, 1]
    area = length = 0.0
    with open_geo(path, **params) as g:
        for c in g.curves:
            lo, hi = (float(v[0]) for v in g.gmsh.model.getParametrizationBounds(1, abs(c)))
            half = 0.5 * (hi - lo) / pieces
            mids = lo + half * (2 * np.arange(pieces) + 1)
            t = (mids[:, None] + half * g6[None, :]).ravel()
            xy = np.asarray(g.gmsh.model.getValue(1, abs(c), t)).reshape(pieces, 6, 3)[..., :2]
            dxy = np.einsum("ij,pjk->pik", D, xy) / half
            w = half * np.broadcast_to(w6, (pieces, 6))
            sign = 1.0 if c > 0 else -1.0
            area += sign * 0.5 * float(np.sum(w * (xy[..., 0] * dxy[..., 1] - xy[..., 1] * dxy[..., 0])))
            length += float(np.sum(w * np.hypot(dxy[..., 0], dxy[..., 1])))
    return abs(area), length


def _rate(ns, errs) -> float:
    return float(-np.polyfit(np.log(ns), np.log(errs), 1)[0])


@pytest.mark.parametrize("kind", ["circle", "ellipse"])
def test_exact_primitives_match_the_seed_shape(meshes_dir, kind):
    """Circle and Ellipse arcs are the curve itself: only quadrature and rounding remain (measured 5e-14)."""
    area, length = gmsh_area_length(meshes_dir / SEEDS[kind][0])
    a_ref, l_ref = parametric_area_length(kind)
    assert abs(area / a_ref - 1) < 1e-12 and abs(length / l_ref - 1) < 1e-12, (kind, area, a_ref, length, l_ref)


#: The spline seeds: the N of the convergence ladder (the file's default N among them) and its measured table,
#: ``python tests/test_meshes.py`` (docs/fe_solver.md): the relative area and length errors of gmsh's curve against
#: the parametric one at each N. The default N is bounded by the fitted model of its column (h = 1/N).
SPLINES = {"peanut": ((32, 64, 128, 256), 128, {"area": (6.107e-05, 3.972e-06, 2.500e-07, 1.565e-08),
                                                 "length": (4.524e-04, 3.163e-05, 2.036e-06, 1.282e-07)}),
           "petal": ((64, 128, 256, 512), 256, {"area": (1.276e-05, 1.002e-06, 6.525e-08, 4.116e-09),
                                                "length": (2.144e-03, 1.661e-04, 1.029e-05, 6.478e-07)})}


def spline_errors(meshes_dir, kind: str, ns) -> dict[str, list[float]]:
    """The relative area and length errors of the spline seed file ``kind`` at ``N`` in ``ns``."""
    a_ref, l_ref = parametric_area_length(kind)
    rows = [gmsh_area_length(meshes_dir / SEEDS[kind][0], N=n) for n in ns]
    return {"area": [abs(a / a_ref - 1) for a, _ in rows], "length": [abs(length / l_ref - 1) for _, length in rows]}


@pytest.mark.parametrize("kind", sorted(SPLINES))
def test_spline_seed_converges_at_fourth_order(meshes_dir, kind):
    """A closed Catmull-Rom spline through N points at equal steps of u: area and length errors O(N^-4)."""
    ns, default_n, table = SPLINES[kind]
    path = meshes_dir / SEEDS[kind][0]
    assert geo_parameters(path)["N"] == default_n
    errs = spline_errors(meshes_dir, kind, ns)
    a_ref, l_ref = parametric_area_length(kind)
    a, length = gmsh_area_length(path)  # the file's own default N
    for name, value in (("area", abs(a / a_ref - 1)), ("length", abs(length / l_ref - 1))):
        rate = _rate(ns, errs[name])
        assert rate >= 4 - 0.2, f"{kind} {name}: observed rate {rate:.2f}, errors {errs[name]} at N = {ns}"
        bound = table_bound([1 / n for n in ns], table[name], 1 / default_n)
        assert value < bound, f"{kind} {name} at the default N = {default_n}: {value:.3e} >= {bound:.3e}"


@pytest.mark.parametrize("kind", sorted(SEEDS))
def test_seed_files_have_the_scene_defaults(meshes_dir, kind):
    """Each seed .geo is centred where the scene's default puts the shape, and its sampled boundary is the curve's."""
    from fem_cell.scene import DEFAULT_CENTER

    name, centre = SEEDS[kind]
    params = geo_parameters(meshes_dir / name)
    assert (params["xc"], params["yc"]) == centre == DEFAULT_CENTER[kind]
    pts = geo_boundary(meshes_dir / name, 4000)
    area, _ = gmsh_area_length(meshes_dir / name)
    # a polygon of n vertices evenly spaced (h = L/n) on a smooth closed curve lacks pi h^2 / 6 of its area
    # (the sum of the segments' areas, kappa h^3 / 12 each, with oint kappa ds = 2 pi); what remains is O(h^4)
    length = np.sum(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1))
    h = length / len(pts)
    assert polygon_area(pts) > 0
    assert abs(polygon_area(pts) + math.pi * h**2 / 6 - area) < 0.01 * math.pi * h**2 / 6, (kind, h)


def test_geo_boundary_on_the_curve_with_parameters(meshes_dir):
    pts = geo_boundary(meshes_dir / "disk.geo", 400, R=0.3, xc=1.0, yc=-2.0)
    r = np.hypot(pts[:, 0] - 1.0, pts[:, 1] + 2.0)
    assert np.abs(r - 0.3).max() < 1e-14
    assert len(pts) == 400 and polygon_area(pts) > 0
    # evenly spaced along the arc, the four arcs' end points among the vertices
    chords = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
    assert chords.std() < 1e-6 * chords.mean()
    for p in ([1.3, -2.0], [1.0, -1.7], [0.7, -2.0], [1.0, -2.3]):
        assert np.min(np.linalg.norm(pts - p, axis=1)) < 1e-14
    e = geo_boundary(meshes_dir / "ellipse.geo", 400, a=0.6, b=0.2)
    assert np.abs((e[:, 0] / 0.6) ** 2 + (e[:, 1] / 0.2) ** 2 - 1).max() < 1e-13


def test_the_same_parameters_do_not_leak_into_the_next_file(meshes_dir):
    """gmsh's parser keeps variables between files: each file must start from its own defaults."""
    big = geo_boundary(meshes_dir / "disk.geo", 64, R=0.9)
    again = geo_boundary(meshes_dir / "disk.geo", 64)
    assert np.hypot(*big.T).max() == pytest.approx(0.9) and np.hypot(*again.T).max() == pytest.approx(0.5)


BOWTIE = ("Point(1) = {0, 0, 0}; Point(2) = {1, 1, 0}; Point(3) = {1, 0, 0}; Point(4) = {0, 1, 0};\n"
          "Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};\n"
          "Curve Loop(1) = {1 : 4}; Plane Surface(1) = {1};\n")
GOOD = "Point(1) = {0, 0, 0}; Point(2) = {1, 0, 0}; Point(3) = {0, 1, 0};\nLine(1) = {1, 2}; Line(2) = {2, 3}; "
BAD_GEO = {
    "syntax": ("Point(1) = {0, 0, 0, 0.1}\nPoin(2) = {1, 0, 0};\n", r"gmsh rejects it: .*line 2: syntax error"),
    "open loop": ("Point(1) = {0, 0, 0}; Point(2) = {1, 0, 0}; Point(3) = {0, 1, 0};\n"
                  "Line(1) = {1, 2}; Line(2) = {2, 3}; Curve Loop(1) = {1, 2}; Plane Surface(1) = {1};\n",
                  "not closed"),
    "self-intersecting": (BOWTIE, "the boundary intersects itself near"),
    "no surface": (GOOD + "Line(3) = {3, 1}; Curve Loop(1) = {1, 2, 3};\n", "defines no surface"),
    "two surfaces": (GOOD + "Line(3) = {3, 1}; Curve Loop(1) = {1, 2, 3}; Plane Surface(1) = {1};\n"
                     "Translate {2, 0, 0} { Duplicata { Surface{1}; } }\n", "defines 2 surfaces"),
    "hole": ("For i In {0 : 7}\n  r = 1 - (i > 3) / 2;\n  Point(i + 1) = {r * Cos(i * Pi / 2), r * Sin(i * Pi / 2), 0};\n"
             "EndFor\nFor i In {0 : 3}\n  Line(i + 1) = {i + 1, (i + 1) % 4 + 1};\n"
             "  Line(i + 5) = {i + 5, (i + 1) % 4 + 5};\nEndFor\n"
             "Curve Loop(1) = {1 : 4}; Curve Loop(2) = {5 : 8}; Plane Surface(1) = {1, 2};\n",
             "more than one closed curve loop"),
}


@pytest.mark.parametrize("case", sorted(BAD_GEO))
def test_bad_geo_one_line(tmp_path, meshes_dir, case):
    text, match = BAD_GEO[case]
    path = tmp_path / "bad.geo"
    path.write_text(text)
    with pytest.raises(GeoFileError, match=match) as exc:
        geo_boundary(path)
    assert "\n" not in str(exc.value) and str(path) in str(exc.value)
    # gmsh's parser is whole again afterwards (an error used to leave the rest of the file in its lexer)
    assert len(geo_boundary(meshes_dir / "disk.geo", 100)) == 100


@pytest.mark.parametrize("name, params, match", [
    ("missing.geo", {}, ".geo file not found"),
    ("disk.geo", {"radius": 0.3}, r"unknown parameter 'radius'; its parameters: R = 0.5, lc = 0.05, xc = 0, yc = 0"),
    ("disk.geo", {"R": float("nan")}, "expected a finite number"),
    ("README.md", {}, "expected a gmsh .geo file"),
])
def test_bad_path_or_parameter(meshes_dir, name, params, match):
    with pytest.raises(GeoFileError, match=match):
        geo_boundary(meshes_dir / name, **params)


def test_scene_from_a_geo_file(tmp_path, meshes_dir):
    from fem_cell.scene import scene_from_dict

    s = scene_from_dict({"shape": {"kind": "polygon", "file": str(meshes_dir / "disk.geo"),
                                   "params": {"R": 0.4}, "n_points": 500}})
    assert len(s.polygon) == 500 and np.abs(np.hypot(*s.polygon.T) - 0.4).max() < 1e-14
    moved = scene_from_dict({"shape": {"kind": "polygon", "file": str(meshes_dir / "ellipse.geo"), "center": [1, 0.5]}})
    assert moved.polygon.mean(axis=0) == pytest.approx([1.0, 0.5], abs=1e-3)


@pytest.mark.parametrize("shape, match", [
    ('kind = "polygon"\nfile = "nowhere.geo"', r"shape.file: .*nowhere.geo: .geo file not found"),
    ('kind = "polygon"\nfile = "MESHES/disk.geo"\nparams = { r = 1 }', r"shape.file: .*unknown parameter 'r'"),
    ('kind = "circle"\nparams = { R = 1 }', "shape.params: only for shape.kind = 'polygon'"),
    ('kind = "polygon"\nfile = "MESHES/disk.geo"\nparams = { R = "big" }', r"shape.params = .*table of numbers"),
    ('kind = "polygon"\nfile = "MESHES/README.md"\nparams = { R = 1 }', "shape.params: only for a gmsh .geo"),
])
def test_scene_bad_geo_input_exit_2(tmp_path, meshes_dir, capsys, shape, match):
    """Through the CLI: one line, exit code 2."""
    import re

    from fem_cell.cli import main

    scene = tmp_path / "s.toml"
    scene.write_text("[shape]\n" + shape.replace("MESHES", str(meshes_dir)) + "\n")
    assert main(["check", str(scene)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(match, err), err


def test_demo_scene_reads_a_meshes_file(scenes_dir):
    from fem_cell.scene import load_scene

    s = load_scene(scenes_dir / "petal_geo.toml")
    assert s["shape.file"].endswith("petal.geo") and s["shape.params"] == {"N": 512.0}
    a_ref, _ = parametric_area_length("petal")
    assert abs(polygon_area(s.polygon) / a_ref - 1) < 1e-4  # sampling at 2000 vertices: pi h^2 / 6 ~ 2e-6
    # the resolved scene (what a run folder keeps for --resume) reads back to the same shape
    import tomllib

    from fem_cell.scene import scene_from_dict, to_toml

    assert np.array_equal(scene_from_dict(tomllib.loads(to_toml(s))).polygon, s.polygon)


def _table() -> None:
    """Print :data:`SPLINES`' tables: the spline seeds' relative errors over N and their rates."""
    for kind, (ns, _, _) in sorted(SPLINES.items()):
        errs = spline_errors(MESHES, kind, ns)
        print(f"{kind}: N = {ns}")
        for name, col in errs.items():
            print(f"| {name} | " + " | ".join(f"{e:.3e}" for e in col) + f" | rate {_rate(ns, col):.2f} |")


if __name__ == "__main__":
    _table()
