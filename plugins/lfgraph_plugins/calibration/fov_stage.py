"""Stage ``pixel-size-fov`` (paper §3.4, Tables 5–6): pixel size, FOV and the yaw step for a wide scene."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import json_attr

POSES_KIND = "checkerboard-poses"


class FovParams(Params):
    board: Annotated[str | None, Field(description="the member capture whose board (fronto-parallel, e.g. at 40 cm) "
                                                   "measures the pixel size; null: the member with metadata fov_board")] = None
    frame_size: Annotated[tuple[int, int] | None, Field(
        description="[N_x, N_y] of eqs. 30–31 (e.g. the full 625 × 434 central view when the board was imaged on a "
                    "crop); null: the corners' image size")] = None
    overlap: Annotated[float, Field(ge=0, lt=1, description="fraction of the horizontal FOV neighbouring captures "
                                                            "share")] = 0.10
    yaw_rule: Annotated[Literal["horizontal", "paper"], Field(
        description="yaw_step_deg: 'horizontal' = horizontal FOV less the overlap; 'paper' = the diagonal FOV (§4)")] = "horizontal"


class PixelSizeFov(Stage):
    id = "pixel-size-fov"
    version = "1"
    description = ("Pixel size from a checkerboard (eqs. 24–27), the imaged extent (30–31), diagonal FOV as the paper "
                   "defines it (28–29) plus horizontal and vertical, the board size recomputed (Table 6), and "
                   "yaw_step_deg for the wide scene; the board's distance from the group's calibration.")
    Params = FovParams
    inputs = ("corners", "calibration")
    metadata_keys = ("fov_board",)
    group_stage = True
    group_kinds = (POSES_KIND,)
    outputs = {"fov_deg": ("kind",), "pixel_size_mm": ("axis",), "yaw_step_deg": ()}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.calibration.fov import field_of_view, paper_fov_check, yaw_step_deg

        name = params.board or next((m for m in ctx.members if (ctx.member_metadata.get(m) or {}).get("fov_board")), None)
        if name is None:
            raise ValueError(f"group {ctx.group}: no board for the pixel size — set params.board or metadata "
                             f"fov_board: true on one member ({', '.join(ctx.members)})")
        if name not in inputs["corners"]:
            raise ValueError(f"group {ctx.group}: board capture {name!r} is not a member ({', '.join(ctx.members)})")
        found = inputs["corners"][name]
        cal = inputs["calibration"]
        if name not in [str(p) for p in cal["pose"].values]:
            raise ValueError(f"capture {name}: not a pose of the calibration, so its distance is unknown")
        centre = np.asarray(cal["board_centre_mm"].sel(pose=name).values, float)
        tilt = float(cal["tilt_deg"].sel(pose=name))
        pattern = tuple(int(v) for v in found.attrs["pattern"])
        square = tuple(float(v) for v in found.attrs["square_mm"])
        image_size = tuple(int(v) for v in found.attrs["image_size"])
        res = field_of_view(np.asarray(found["corners"].values), pattern, square, image_size=image_size,
                            distance_mm=float(centre[2]), frame_size=params.frame_size)
        step = yaw_step_deg(res.fov_deg, overlap=params.overlap, rule=params.yaw_rule)
        kinds = ["diagonal", "horizontal", "vertical"]
        true_size = ((pattern[0] + 1) * square[0], (pattern[1] + 1) * square[1])
        return xr.Dataset(
            {"fov_deg": ("kind", [res.fov_deg[k] for k in kinds]),
             "pixel_size_mm": ("axis", list(res.pixel_size_mm)),
             "extent_mm": ("extent", list(res.extent_mm)),
             "board_size_mm": ("axis", list(res.board_size_mm)),
             "board_true_size_mm": ("axis", list(true_size)),
             "distance_mm": ((), res.distance_mm),
             "board_tilt_deg": ((), tilt),
             "yaw_step_deg": ((), step),
             "paper_yaw_step_deg": ((), res.fov_deg["diagonal"]),
             "gap_with_paper_step_deg": ((), res.fov_deg["diagonal"] - res.fov_deg["horizontal"])},
            coords={"kind": kinds, "axis": ["x", "y"], "extent": ["W", "H", "d"]},
            attrs=json_attr({"board_capture": name, "frame_size": list(params.frame_size or image_size),
                             "yaw_rule": params.yaw_rule, "overlap": params.overlap,
                             "corner_1": res.corner_1, "paper_numbers": paper_fov_check(),
                             "note": "FOV = 2 atan(e / 2z), e = d (diagonal, eq. 28–29), W or H; z = the board "
                                     "centre's depth from the calibration (projection centre)"}))

    def summarize(self, ds, ctx):
        d, h, v = (float(x) for x in ds["fov_deg"].values)
        px, py = (float(x) for x in ds["pixel_size_mm"].values)
        bw, bh = (float(x) for x in ds["board_size_mm"].values)
        return [f"pixel {px:.4f} × {py:.4f} mm at {float(ds['distance_mm']):.1f} mm; FOV diagonal {d:.2f}°, horizontal "
                f"{h:.2f}°, vertical {v:.2f}°; board {bw:.1f} × {bh:.1f} mm; yaw step {float(ds['yaw_step_deg']):.2f}° "
                f"({ds.attrs['yaw_rule']}; the paper's diagonal step leaves a {float(ds['gap_with_paper_step_deg']):.2f}° gap)"]
