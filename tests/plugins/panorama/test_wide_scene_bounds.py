"""wide-scene: a stated yaw is finite and bounded, and the captures fit one turn (issue 17, item 7).

Before: NaN failed deep inside, ±1e6° asked for a 197 GiB cylinder, and −360/0/+360 gave exit 0 with one
direction laid three times round a cylinder more than one turn long. Each is now refused naming the capture,
the key and the bound, before the cylinder is allocated. The images are small random textures: every check
runs before any view is matched or merged.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from pydantic import ValidationError

from lfgraph.model import FOCAL_STACK_VAR, make_light_field
from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.panorama.stage import WideScene

FX, W, H = 300.0, 64, 48
K = np.array([[FX, 0, (W - 1) / 2], [0, FX, (H - 1) / 2], [0, 0, 1.0]])
HFOV = math.degrees(math.atan((W - 0.5 - K[0, 2]) / FX) - math.atan((-0.5 - K[0, 2]) / FX))


def _inputs(n):
    rng = np.random.default_rng(0)
    stacks, views = {}, {}
    for i in range(n):
        img = rng.random((1, H, W, 3)).astype(np.float32)
        stacks[f"cap{i}"] = xr.Dataset({FOCAL_STACK_VAR: (("alpha", "y", "x", "channel"), img)},
                                       coords={"alpha": [0.0], "channel": ["R", "G", "B"]})
        views[f"cap{i}"] = make_light_field(img[0][None, None])
    return {"stack": stacks, "views": views}


def _run(yaws, **params):
    members = tuple(f"cap{i}" for i in range(len(yaws)))
    meta = {m: {"calibration": {"camera_matrix": K.tolist()}, **({"yaw_deg": y} if y is not None else {})}
            for m, y in zip(members, yaws)}
    ctx = StageContext(capture="_groups/g", node="wide", group="g", members=members, member_metadata=meta)
    return WideScene().run(_inputs(len(yaws)), WideScene.Params(yaw="stated", **params), ctx)


@pytest.mark.parametrize("bad", [float("nan"), 1e6, -1e6, float("inf")])
def test_a_stated_yaw_outside_the_bound_names_the_capture_and_key(bad):
    with pytest.raises(ValueError) as err:
        _run([-20.0, bad, 20.0])
    assert str(err.value) == (f"wide-scene of group 'g': capture 'cap1': metadata.yaw_deg = {bad!r}: a yaw must be a "
                              f"finite angle within ±180°, got {bad!r}")
    with pytest.raises(ValueError, match=r"capture 'cap1': metadata.yaw_deg = 'left': Input should be a valid number"):
        _run([-20.0, "left", 20.0])


def test_one_direction_three_times_is_refused():
    """−360 / 0 / +360: out of the bound; −180 / 0 / +180 is in it but −180 and +180 are one direction."""
    with pytest.raises(ValueError, match=r"capture 'cap0': metadata.yaw_deg = -360.0: .*±180°"):
        _run([-360.0, 0.0, 360.0])
    with pytest.raises(ValueError, match=r"captures 'cap0' and 'cap2' are stated at one direction"):
        _run([-180.0, 0.0, 180.0])


def test_more_than_one_turn_is_refused_before_the_cylinder_is_built(monkeypatch):
    import lfgraph_plugins.panorama.cylinder as cylinder

    def no_merge(*a, **k):
        raise AssertionError("the cylinder must not be built")

    monkeypatch.setattr(cylinder, "merge_on_cylinder", no_merge)
    yaws = [-175.0, -60.0, 60.0, 175.0]  # 350° of yaw + one 12° view > 360°
    with pytest.raises(ValueError, match=rf"plus one view of {HFOV:.1f}° span {350 + HFOV:.1f}°, more than one turn "
                                         r"\(360°\) of the cylinder"):
        _run(yaws)


@pytest.mark.parametrize("step, cause", [(float("nan"), "finite angle within ±180°, got nan"),
                                         (float("inf"), "finite angle within ±180°, got inf"),
                                         (-1e6, "finite angle within ±180°, got -1000000.0"),
                                         (0.0, "yaw_step_deg 0 lays every capture")])
def test_yaw_step_is_validated_by_the_params_model(step, cause):
    with pytest.raises(ValidationError, match=cause) as err:
        WideScene.Params(yaw_step_deg=step)
    assert "yaw_step_deg" in str(err.value)


def test_focal_px_is_bounded():
    with pytest.raises(ValidationError, match=r"focal_px[\s\S]*less than or equal to 100000"):
        WideScene.Params(focal_px=1e9)


def test_a_valid_stated_set_still_merges():
    out = _run([-10.0, 0.0, 10.0])
    assert np.allclose(out["yaw_deg"].values, [-10.0, 0.0, 10.0])
    assert out.sizes["x"] == pytest.approx(math.radians(20.0 + HFOV) * FX, abs=2)
