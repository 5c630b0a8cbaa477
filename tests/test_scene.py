"""Scene files: defaults, overrides, and one clear message for every kind of bad input."""

import math

import numpy as np
import pytest

from fem_cell.errors import SceneError
from fem_cell.scene import PAPER_T, SCHEMA, load_scene, scene_from_dict, to_toml
from fem_cell.shapes import polygon_area, write_polygon_file


def test_defaults_are_the_paper_settings():
    s = load_scene()
    assert s.params.b0 == 20 and s.params.beta == 5 and s.params.C2 == 1 and s.params.gamma == 1
    assert s.params.Vd == pytest.approx(2 * 5 / math.pi**2)
    assert s.h == pytest.approx(1 / 30) and s.grid_shape() == (181, 91)  # 180 x 90 cells over 6 x 3
    assert s.T == pytest.approx(50000 * (1 / 30) ** 2 / (5 * 20))
    assert s["method.fd.reinit_every"] == 100
    assert s["output.every"] == pytest.approx(PAPER_T / 10)


@pytest.mark.parametrize("name", ["circle", "ellipse", "peanut", "petal"])
def test_seed_scenes_load(scenes_dir, name):
    s = load_scene(scenes_dir / f"{name}.toml")
    assert s["shape.kind"] == name
    assert polygon_area(s.polygon) > 0.5  # counter-clockwise, cell-sized


def test_resolved_scene_round_trips(tmp_path, scenes_dir):
    s = load_scene(scenes_dir / "peanut.toml", ["grid.h=0.05", "method.fe.degree=2", 'method.name="fd"'])
    p = tmp_path / "resolved.toml"
    p.write_text(to_toml(s))
    s2 = load_scene(p)
    assert s2.values == s.values
    assert s2.h == 0.05 and s2["method.fe.degree"] == 2 and s2.method == "fd"


def test_override_bare_string_and_with_changes():
    s = load_scene(None, ["method.name=fd"])
    assert s.method == "fd"
    s2 = s.with_changes(**{"grid.h": 0.1})
    assert s2.h == 0.1 and s.h == pytest.approx(1 / 30)


def test_vd_follows_beta():
    assert load_scene(None, ["model.beta=3"]).params.Vd == pytest.approx(6 / math.pi**2)


BAD = [
    ("[model]\nbta = 5\n", r"unknown key 'model\.bta'; did you mean 'beta'\?"),
    ("[modle]\nbeta = 5\n", r"unknown key 'modle'; did you mean 'model'\?"),
    ('[model]\nb0 = "20"\n', r"model\.b0 = '20': expected a number, got a string"),
    ("[model]\nb0 = -1\n", r"model\.b0 = -1\.0: must be a number > 0"),
    ("[grid]\nh = 0\n", r"grid\.h = 0\.0: must be a number > 0"),
    ("[time]\nT = -0.5\n", r"time\.T = -0\.5: must be a number > 0"),
    ("[method.fe]\nmesh_size = 0\n", r"method\.fe\.mesh_size = 0\.0: must be a number > 0"),
    ("[method.fe]\ndegree = 3\n", r"method\.fe\.degree = 3: allowed: 1, 2"),
    ("[method]\nname = \"fem\"\n", r"method\.name = 'fem': allowed: 'fe', 'fd'"),
    ("[method.fe]\nmesh_sise = 0.1\n", r"unknown key 'method\.fe\.mesh_sise'; did you mean 'mesh_size'\?"),
    ("[model]\nterms = [\"protrusion\", \"flow\"]\n", r"unknown entry 'flow'"),
    ("[grid]\nfollow = 1\n", r"grid\.follow = 1: expected true or false"),
    ("[grid]\nextent = [0, 1, 0]\n", r"grid\.extent .*expected a list of 4 numbers, got 3"),
    ("[grid]\nextent = [1, 0, 0, 3]\n", r"grid\.extent .*xmax > xmin"),
    ("[grid]\nh = 0.07\n", r"grid\.h = 0\.07: must divide the x-width 6"),
    ("[shape]\nradius = 2.0\n", r"shape: the circle spans .* does not fit inside grid\.extent"),
    ("[shape]\ncenter = [4.4, 0]\n", r"does not fit inside grid\.extent"),
    ("[shape]\nkind = \"polygon\"\n", r"shape\.file: required when shape\.kind = 'polygon'"),
    ("[shape]\nkind = \"polygon\"\nfile = \"nope.txt\"\n", r"shape\.file: .*nope\.txt: polygon file not found"),
    ("[shape]\nkind = \"square\"\n", r"shape\.kind = 'square': allowed: 'circle'"),
    ("model = 3\n", r"'model' must be a table"),
    ("[model\nb0 = 1\n", r"not valid TOML"),
    ("[time]\ndt = 1.0\nT = 0.5\n", r"time\.dt = 1\.0: must not exceed time\.T"),
]


@pytest.mark.parametrize("text,pattern", BAD, ids=[b[1][:30] for b in BAD])
def test_bad_scene_one_clear_message(write_scene, text, pattern):
    path = write_scene(text)
    with pytest.raises(SceneError, match=pattern) as info:
        load_scene(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(path))


def _polygon(write_scene, tmp_path, body: str):
    (tmp_path / "poly.txt").write_text(body)
    return write_scene('[shape]\nkind = "polygon"\nfile = "poly.txt"\n')


def test_polygon_ok(write_scene, tmp_path):
    path = _polygon(write_scene, tmp_path, "# square\n0, 0\n0.5, 0\n0.5 0.5\n0, 0.5\n0, 0\n")
    s = load_scene(path)
    assert polygon_area(s.polygon) == pytest.approx(0.25)  # reoriented counter-clockwise


def test_open_polygon_is_closed_implicitly_and_logged(write_scene, tmp_path, caplog):
    """A vertex list without the repeated first point is the same square, and the log says it was closed."""
    closed = load_scene(_polygon(write_scene, tmp_path, "0, 0\n0.5, 0\n0.5, 0.5\n0, 0.5\n0, 0\n")).polygon
    with caplog.at_level("WARNING", logger="fem_cell.shapes"):
        s = load_scene(_polygon(write_scene, tmp_path, "0, 0\n0.5, 0\n0.5, 0.5\n0, 0.5\n"))
    np.testing.assert_array_equal(s.polygon, closed)
    assert "closing the polygon implicitly" in caplog.text and "poly.txt" in caplog.text
    with pytest.raises(SceneError, match=r"poly\.txt: the polygon intersects itself: the edge from line 2 to 3 crosses the edge from line 4 to 1"):
        load_scene(_polygon(write_scene, tmp_path, "0, 0\n0.5, 0\n0, 0.5\n0.5, 0.5\n"))


@pytest.mark.parametrize("body,pattern", [
    ("0, 0\n0.5, 0.5\n0.5, 0\n0, 0.5\n0, 0\n", r"poly\.txt: the polygon intersects itself: the edge from line 1"),
    ("0, 0\n0.5, 0\nzero, 0.5\n0, 0\n", r"poly\.txt:3: expected two numbers"),
    ("0, 0\n0.5, 0\n0, 0\n", r"needs at least 3 distinct points"),
])
def test_polygon_errors_name_file_and_line(write_scene, tmp_path, body, pattern):
    with pytest.raises(SceneError, match=pattern):
        load_scene(_polygon(write_scene, tmp_path, body))


def test_polygon_written_by_us_reads_back(tmp_path):
    theta = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    pts = np.c_[0.3 * np.cos(theta), 0.2 * np.sin(theta)]
    write_polygon_file(tmp_path / "p.txt", pts, header="an ellipse")
    s = scene_from_dict({"shape": {"kind": "polygon", "file": str(tmp_path / "p.txt")}})
    np.testing.assert_allclose(s.polygon, pts, atol=1e-11)


def test_schema_defaults_are_valid():
    # every default passes its own check (a schema typo would surface here)
    for sec, keys in SCHEMA.items():
        for name, key in keys.items():
            if key.default is not None and key.check is not None:
                assert key.check(key.default), f"{sec}.{name}"


def test_top_level_accuracy_key(write_scene):
    # a top-level key: in the file before any table, by --set without a section, and in the printed scene
    assert load_scene()["accuracy"] == 1e-3
    s = load_scene(write_scene("accuracy = 1e-4\n[model]\nbeta = 2.0\n"))
    assert s["accuracy"] == 1e-4 and s["model.beta"] == 2.0
    assert load_scene(None, ["accuracy=2e-3"])["accuracy"] == 2e-3
    assert s.with_changes(accuracy=5e-4)["accuracy"] == 5e-4
    text = to_toml(s)
    assert text.index("accuracy = 0.0001") < text.index("[model]")
    assert load_scene(write_scene(text, "round.toml"))["accuracy"] == 1e-4
    assert s.to_dict()["accuracy"] == 1e-4


@pytest.mark.parametrize("bad", ["0", "0.1", "-1e-3", '"fine"'])
def test_accuracy_out_of_range_is_one_line(write_scene, bad):
    with pytest.raises(SceneError, match=r"accuracy = .*(a number in \(0, 0.1\)|a number)"):
        load_scene(write_scene(f"accuracy = {bad}\n"))


def test_unknown_top_level_key_names_the_top_level_keys(write_scene):
    with pytest.raises(SceneError, match="unknown key 'acuracy'; did you mean 'accuracy'"):
        load_scene(write_scene("acuracy = 1e-3\n"))
