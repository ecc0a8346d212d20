"""The viewer page's files, read back without a browser: what ``scene.js`` and the images say is
checked against the inputs the test chose (colours, α values, ROIs, the α map), never against a
second run of the writer."""

import base64
import json
import os
from importlib import resources

import cv2
import numpy as np
import pytest

from lfgraph_plugins.viewer.page import Level, Projection, SceneObject, write_viewer

H, W = 24, 40
# pure colours (R, G, B): a swapped channel order or a wrong image per level shows at once
RED, GREEN, BLUE = (220, 20, 20), (20, 200, 30), (30, 40, 210)
PIN = Projection("pinhole", 50.0)


def _image(rgb) -> np.ndarray:
    return np.broadcast_to(np.array(rgb, np.uint8), (H, W, 3)).copy()


def _scene(folder) -> dict:
    text = (folder / "scene.js").read_text(encoding="utf-8")
    prefix = "window.LFGRAPH_SCENE = "
    assert text.startswith(prefix) and text.endswith(";\n")
    return json.loads(text[len(prefix):-2])


def _levels():
    # given out of α order: the page lists them sorted by α
    return [Level(0.4, _image(BLUE), "far", object="vase"), Level(-0.3, _image(RED), "near"),
            Level(0.05, _image(GREEN), "middle", object="book")]


def _rgb_of_file(path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert bgr.shape == (H, W, 3)
    return bgr[..., ::-1].reshape(-1, 3).mean(axis=0)


def test_levels_are_sorted_by_alpha_and_each_image_is_its_own_colour(tmp_path):
    out = tmp_path / "not" / "yet" / "there"  # parents created too
    page = write_viewer(out, levels=_levels(), objects=[], alpha_map=None, projection=PIN)
    assert page == out / "index.html"
    scene = _scene(out)
    assert [lv["alpha"] for lv in scene["levels"]] == [-0.3, 0.05, 0.4]
    assert [lv["label"] for lv in scene["levels"]] == ["near", "middle", "far"]
    assert [lv["object"] for lv in scene["levels"]] == [None, "book", "vase"]
    assert (scene["width"], scene["height"]) == (W, H)
    for lv, rgb in zip(scene["levels"], (RED, GREEN, BLUE)):
        assert lv["file"] == f"level_{scene['levels'].index(lv):02d}.jpg"
        data = (out / lv["file"]).read_bytes()
        # the data: URI is the file's own bytes
        head, _, b64 = lv["src"].partition(",")
        assert head == "data:image/jpeg;base64" and base64.b64decode(b64) == data
        np.testing.assert_allclose(_rgb_of_file(out / lv["file"]), rgb, atol=6)
    # the level nearest α = 0 is shown first
    assert scene["start_level"] == 1


def test_objects_get_their_own_level_else_the_nearest_alpha(tmp_path):
    objects = [SceneObject("vase", [1, 5, 2, 9], 0.38, distance_mm=812.5),
               SceneObject("cup", [3.0, 7.0, 4.0, 11.0], -0.2),  # no level of its own: nearest α is -0.3
               SceneObject("book", [0, 4, 0, 4], 0.0),
               SceneObject("plate", [0, 2, 0, 2], 0.33)]  # nearest α is 0.4, the last level
    write_viewer(tmp_path, levels=_levels(), objects=objects, alpha_map=None, projection=PIN)
    got = {o["name"]: o for o in _scene(tmp_path)["objects"]}
    assert [o["name"] for o in _scene(tmp_path)["objects"]] == ["vase", "cup", "book", "plate"]
    assert got["vase"] == {"name": "vase", "roi": [1, 5, 2, 9], "alpha": 0.38, "distance_mm": 812.5, "level": 2}
    assert got["cup"]["level"] == 0 and got["cup"]["roi"] == [3, 7, 4, 11] and got["cup"]["distance_mm"] is None
    assert all(isinstance(c, int) for c in got["cup"]["roi"])
    assert got["book"]["level"] == 1 and got["plate"]["level"] == 2


def test_projection_focal_and_centre(tmp_path):
    write_viewer(tmp_path / "a", levels=_levels(), objects=[], alpha_map=None, projection=Projection("pinhole", 123.5))
    scene = _scene(tmp_path / "a")
    assert scene["projection"] == "pinhole" and scene["focal_px"] == 123.5
    # default: the image centre in pixel-centre coordinates
    assert (scene["cx"], scene["cy"]) == ((W - 1) / 2, (H - 1) / 2)
    assert scene["distance_model"] is None and scene["alpha_map"] is None
    write_viewer(tmp_path / "b", levels=_levels(), objects=[], alpha_map=None,
                 projection=Projection("cylinder", 7, (3, 4.5)), distance_model={"a": 1, "b": 2.5, "z0_mm": -3, "extra": 9})
    scene = _scene(tmp_path / "b")
    assert scene["projection"] == "cylinder" and (scene["cx"], scene["cy"]) == (3.0, 4.5)
    assert scene["distance_model"] == {"a": 1.0, "b": 2.5, "z0_mm": -3.0}
    assert isinstance(scene["focal_px"], float)


def _decoded_alpha_map(entry) -> np.ndarray:
    q = np.frombuffer(base64.b64decode(entry["data"]), "<u2").reshape(entry["height"], entry["width"])
    return np.where(q == 65535, np.nan, entry["offset"] + q.astype(np.float64) * entry["scale"])


def test_the_alpha_map_decodes_to_the_input_within_one_step_and_gaps_stay_gaps(tmp_path):
    rng = np.random.default_rng(3)
    alpha = rng.uniform(-0.7, 0.9, (9, 13))
    alpha[2, 3] = np.nan
    alpha[0, 0], alpha[8, 12] = -0.7, 0.9  # the range ends, exactly
    write_viewer(tmp_path, levels=_levels(), objects=[], alpha_map=alpha.astype(np.float32), projection=PIN)
    entry = _scene(tmp_path)["alpha_map"]
    assert (entry["width"], entry["height"]) == (13, 9)
    assert entry["offset"] == pytest.approx(-0.7) and entry["scale"] == pytest.approx(1.6 / 65534)
    got = _decoded_alpha_map(entry)
    assert np.isnan(got[2, 3]) and np.isfinite(np.delete(got.ravel(), 2 * 13 + 3)).all()
    np.testing.assert_allclose(got, alpha, atol=1.6 / 65534, equal_nan=True)
    q = np.frombuffer(base64.b64decode(entry["data"]), "<u2")
    assert q.max() == 65535 and np.sort(q)[-2] == 65534 and q.min() == 0


def test_a_half_precision_alpha_map_decodes_as_well(tmp_path):
    # float16 cannot hold the 0 … 65534 steps: the steps are computed in float64 whatever the input
    alpha = np.linspace(-1.0, 1.0, 60, dtype=np.float16).reshape(6, 10)
    write_viewer(tmp_path, levels=_levels(), objects=[], alpha_map=alpha, projection=PIN)
    got = _decoded_alpha_map(_scene(tmp_path)["alpha_map"])
    np.testing.assert_allclose(got, alpha.astype(np.float64), atol=2.0 / 65534)


def test_a_constant_alpha_map_decodes_to_its_value(tmp_path):
    alpha = np.full((4, 6), 0.25)
    alpha[1, 1] = np.nan
    write_viewer(tmp_path, levels=_levels(), objects=[], alpha_map=alpha, projection=PIN)
    entry = _scene(tmp_path)["alpha_map"]
    assert entry["scale"] == 1.0 and entry["offset"] == 0.25
    np.testing.assert_array_equal(_decoded_alpha_map(entry), alpha)


def test_page_title_is_escaped_and_the_script_is_the_shipped_one(tmp_path):
    write_viewer(tmp_path, levels=_levels(), objects=[], alpha_map=None, projection=PIN, title='Tom & "Jerry" <3')
    html = (tmp_path / "index.html").read_text(encoding="utf-8")
    assert "<title>Tom &amp; &quot;Jerry&quot; &lt;3</title>" in html and "__TITLE__" not in html
    assert _scene(tmp_path)["title"] == 'Tom & "Jerry" <3'
    static = resources.files("lfgraph_plugins.viewer") / "static"
    assert (tmp_path / "viewer.js").read_text(encoding="utf-8") == (static / "viewer.js").read_text(encoding="utf-8")
    write_viewer(tmp_path / "d", levels=_levels(), objects=[], alpha_map=None, projection=PIN)
    assert _scene(tmp_path / "d")["title"] == "lfgraph scene"
    assert "<title>lfgraph scene</title>" in (tmp_path / "d" / "index.html").read_text(encoding="utf-8")


def test_jpeg_quality_is_the_one_asked_for(tmp_path):
    rng = np.random.default_rng(0)
    noisy = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    for quality in (92, 40):  # 92: the documented default
        kw = {} if quality == 92 else {"quality": quality}
        write_viewer(tmp_path / str(quality), levels=[Level(0.0, noisy, "n")], objects=[], alpha_map=None,
                     projection=Projection("pinhole", 1.0), **kw)
        ok, ref = cv2.imencode(".jpg", np.ascontiguousarray(noisy[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
        assert ok and (tmp_path / str(quality) / "level_00.jpg").read_bytes() == ref.tobytes()


@pytest.mark.parametrize("kw, message", [
    ({"levels": []}, "no depth images to show"),
    ({"projection": Projection("fisheye", 1.0)}, "unknown projection 'fisheye' (choose from ['pinhole', 'cylinder'])"),
    ({"levels": [Level(0.0, _image(RED), "a"), Level(0.1, np.zeros((H, W + 1, 3), np.uint8), "b")]},
     "depth image 'b' is (24, 41, 3) uint8, expected (24, 40, 3) uint8"),
    ({"levels": [Level(0.0, _image(RED), "a"), Level(0.1, _image(RED).astype(np.uint16), "c")]},
     "depth image 'c' is (24, 40, 3) uint16, expected (24, 40, 3) uint8"),
    ({"levels": [Level(0.0, np.zeros((H, W), np.uint8), "g")]},
     "depth image 'g' is (24, 40) uint8, expected (24, 40) uint8"),
    ({"alpha_map": np.full((3, 3), np.nan)}, "the α map holds no finite value"),
])
def test_bad_input_is_refused_naming_the_cause_and_writes_nothing(tmp_path, kw, message):
    args = {"levels": _levels(), "objects": [], "alpha_map": None, "projection": Projection("pinhole", 1.0), **kw}
    with pytest.raises(ValueError) as err:
        write_viewer(tmp_path / "out", **args)
    assert str(err.value) == message
    assert not (tmp_path / "out").exists()


def test_an_image_jpeg_cannot_hold_is_refused_naming_the_cause(tmp_path):
    wide = np.zeros((2, 65501, 3), np.uint8)  # JPEG's largest dimension is 65500 pixels
    with pytest.raises(ValueError) as err:
        write_viewer(tmp_path, levels=[Level(0.0, wide, "wide")], objects=[], alpha_map=None, projection=PIN)
    assert str(err.value) == "JPEG encoding failed"


def test_the_flat_projection_keywords_of_before_and_their_misuse(tmp_path):
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        write_viewer(tmp_path, levels=_levels(), objects=[], alpha_map=None, projection="cylinder", focal_px=12)
    assert [str(w.message) for w in caught] == [
        "write_viewer() with projection='kind', focal_px= and centre= is deprecated (they go in the next release): "
        "pass projection=Projection(kind, focal_px, centre)"]
    assert caught[0].category is DeprecationWarning
    if "MUTANT_UNDER_TEST" not in os.environ:  # mutmut's trampoline adds a frame between caller and callee
        assert caught[0].filename == __file__  # the warning names the caller's line
    scene = _scene(tmp_path)
    assert (scene["projection"], scene["focal_px"], scene["cx"], scene["cy"]) == ("cylinder", 12.0, (W - 1) / 2,
                                                                                 (H - 1) / 2)
    usage = "write_viewer(): pass projection=Projection(kind, focal_px, centre) "
    for kw, got in [({"projection": "pinhole", "focal_px": 1, "zoom": 2}, "projection='pinhole' and keywords "
                                                                         "['focal_px', 'zoom']"),
                    ({"projection": "pinhole", "centre": (1, 2)}, "projection='pinhole' and keywords ['centre']"),
                    ({"projection": PIN, "focal_px": 3}, f"projection={PIN!r} and keywords ['focal_px']")]:
        with pytest.raises(TypeError) as err:
            write_viewer(tmp_path / "bad", levels=_levels(), objects=[], alpha_map=None, **kw)
        assert str(err.value) == usage + f"(got {got})"
    assert not (tmp_path / "bad").exists()
