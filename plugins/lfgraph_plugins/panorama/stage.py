"""Group stage ``wide-scene``: captures turned about the vertical axis → one wide image per depth.

Per neighbouring pair (group order = left to right) the relative yaw is estimated from the
central views (:mod:`.yaw`) when they overlap, else taken from the stated yaws (catalog
``metadata.yaw_deg`` of each capture, or ``yaw_step_deg``); then every depth image (focal-stack
slice) of every capture is put on one cylinder (:mod:`.cylinder`), seams blended, gaps left as
gaps. Objects (``search`` inputs) and α maps (``depth`` inputs) are carried into wide-image
coordinates for the viewer.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
import xarray as xr
from pydantic import AfterValidator, Field, ValidationError, field_validator

from lfgraph import Params, Stage
from lfgraph.model import FOCAL_STACK_DIMS, FOCAL_STACK_VAR, centre_view, json_attr

PROJECTION_ATTR = "viewer_projection"  # read by vr-viewer
K_TOLERANCE = 1e-3  # relative difference of camera matrices still taken as one camera
#: A stated yaw (and a yaw step) is a finite angle in −YAW_BOUND_DEG … +YAW_BOUND_DEG.
YAW_BOUND_DEG = 180.0
#: The largest focal length (decoded px) of the cylinder: its width is ≤ 2π × this.
MAX_FOCAL_PX = 1e5


def _bounded_yaw(value: float) -> float:
    if not (math.isfinite(value) and -YAW_BOUND_DEG <= value <= YAW_BOUND_DEG):
        raise ValueError(f"a yaw must be a finite angle within ±{YAW_BOUND_DEG:g}°, got {value!r}")
    return value


Yaw = Annotated[float, AfterValidator(_bounded_yaw)]


class StatedYaw(Params):
    """A capture's catalog ``metadata.yaw_deg``: finite, within ±180°."""

    yaw_deg: Yaw | None = None


class WideSceneParams(Params):
    yaw: Literal["estimate", "stated"] = Field(
        default="estimate", description="estimate neighbours' yaw from the central views where they overlap, or use the stated yaws")
    yaw_step_deg: Yaw | None = Field(
        default=None, description="stated yaw between neighbours (e.g. a calibrated yaw_step_deg, or the paper's 36.67°) "
                                  "when the captures' metadata give no yaw_deg; finite, non-zero, within ±180°")
    min_overlap: Annotated[float, Field(ge=0, le=1)] = Field(
        default=0.2, description="least shared fraction of the view width for an estimate to be used")
    feather_px: Annotated[float, Field(ge=1)] = Field(default=16.0, description="seam blending ramp width")
    focal_px: Annotated[float, Field(gt=0, le=MAX_FOCAL_PX, allow_inf_nan=False)] | None = Field(
        default=None, description="focal length in decoded pixels when the captures carry no central-view calibration")

    @field_validator("yaw_step_deg")
    @classmethod
    def _step_turns(cls, value):
        if value == 0:
            raise ValueError("yaw_step_deg 0 lays every capture in one direction: give a non-zero step within ±180°")
        return value


class WideScene(Stage):
    id = "wide-scene"
    version = "1"
    description = ("Group stage: relative yaw of neighbouring captures (SIFT + pure rotation H = K R K⁻¹ on the central "
                   "views; stated yaw where they do not overlap), every focal-stack slice merged on one cylinder "
                   "(blended seams, gaps kept), α maps and object ROIs carried over.")
    Params = WideSceneParams
    inputs = ("stack", "views")
    optional_inputs = ("search", "depth", "calibration", "fov")  # calibration / fov: the calibration plugin's stores
    group_stage = True
    min_members = 2
    outputs = {FOCAL_STACK_VAR: FOCAL_STACK_DIMS, "coverage": ("y", "x"), "alpha_map": ("y", "x"), "yaw_deg": ("member",)}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.panorama.cylinder import capture_maps, capture_to_wide, merge_on_cylinder
        from lfgraph_plugins.panorama.yaw import YawNotEstimable, estimate_relative_yaw

        where = f"wide-scene of group {ctx.group!r}"
        members = list(ctx.members or inputs["stack"].keys())
        stacks = {m: inputs["stack"][m] for m in members}
        views = {m: inputs["views"][m] for m in members}
        for m in members:
            if FOCAL_STACK_VAR not in stacks[m]:
                raise ValueError(f"{where}: capture {m!r}: input 'stack' has no {FOCAL_STACK_VAR!r} (has {sorted(stacks[m].data_vars)})")
        shapes = {m: stacks[m][FOCAL_STACK_VAR].shape for m in members}
        if len(set(shapes.values())) != 1:
            raise ValueError(f"{where}: captures differ in size: " + ", ".join(f"{m} {s}" for m, s in shapes.items()))
        grids = {m: tuple(np.round(stacks[m]["alpha"].values, 9)) for m in members}
        if len(set(grids.values())) != 1:
            raise ValueError(f"{where}: captures differ in their α grids: " + ", ".join(members))
        calibration = inputs.get("calibration")
        if calibration is not None:  # a camera-calibration store: one camera matrix for every capture
            if "camera_matrix" not in calibration:
                raise ValueError(f"{where}: input 'calibration' has no 'camera_matrix' (has {sorted(calibration.data_vars)})")
            ks = {m: np.asarray(calibration["camera_matrix"].values, float) for m in members}
        else:
            ks = {m: _camera_matrix(views[m], stacks[m], ctx.member_metadata.get(m, {}), params, shapes[m])
                  for m in members}
        k = _one_camera(ks, members, where)
        step = params.yaw_step_deg
        fov = inputs.get("fov")
        if step is None and fov is not None and "yaw_step_deg" in fov:  # the FOV calibration's yaw step
            step = float(fov["yaw_step_deg"].values)
        stated = [_stated_yaw(_checked_yaw(ctx.member_metadata.get(m, {}), m, where), step, i, len(members))
                  for i, m in enumerate(members)]
        _check_stated_directions(members, stated, where)
        _, ny, nx, _ = shapes[members[0]]
        hfov = float(np.degrees(np.arctan((nx - 0.5 - k[0, 2]) / k[0, 0]) - np.arctan((-0.5 - k[0, 2]) / k[0, 0])))
        centres = {m: _central_view(views[m]) for m in members}
        steps, sources, estimates = [], [], []
        for a, b, sa, sb in zip(members, members[1:], stated, stated[1:]):
            est, why = None, "yaw: stated"
            if params.yaw == "estimate":
                try:
                    e = estimate_relative_yaw(centres[a], centres[b], k=k)
                    overlap = 1 - abs(e.yaw_deg) / hfov
                    if overlap >= params.min_overlap:
                        est = e
                    else:
                        why = f"estimate {e.yaw_deg:+.3f}° leaves {overlap:.0%} overlap (< {params.min_overlap:.0%})"
                except YawNotEstimable as exc:
                    why = f"not estimable: {exc}"
            if est is not None:
                steps.append(est.yaw_deg)
                sources.append("estimated")
                estimates.append({"pair": [a, b], "yaw_deg": est.yaw_deg, "pitch_deg": est.pitch_deg,
                                  "roll_deg": est.roll_deg, "inliers": est.inliers, "residual_deg": est.residual_deg})
            elif sa is not None and sb is not None:
                steps.append(sb - sa)
                sources.append("stated")
                estimates.append({"pair": [a, b], "yaw_deg": sb - sa, "note": why})
            else:
                raise ValueError(f"{where}: the yaw between captures {a!r} and {b!r} cannot be estimated ({why}) and "
                                 "is not stated: give each capture metadata.yaw_deg or params.yaw_step_deg")
        yaws = np.concatenate([[0.0], np.cumsum(steps)])
        mid = (len(members) - 1) // 2
        anchor = stated[mid] if stated[mid] is not None else 0.0
        yaws = yaws - yaws[mid] + anchor
        _check_one_turn(members, yaws, sources, hfov, where)  # before the cylinder is allocated
        images = [np.asarray(stacks[m][FOCAL_STACK_VAR].values, np.float32) for m in members]
        wide, coverage, geo = merge_on_cylinder(images, yaws_deg=list(yaws), k=k, feather=params.feather_px)
        data = {FOCAL_STACK_VAR: (FOCAL_STACK_DIMS, wide), "coverage": (("y", "x"), coverage),
                "yaw_deg": (("member",), yaws)}
        depth = inputs.get("depth")
        if depth:
            data["alpha_map"] = (("y", "x"), _merge_alpha_maps(depth, members, yaws, k, geo, (ny, nx), where, capture_maps))
        objects = _objects(inputs.get("search"), members, yaws, k, geo, capture_to_wide, (ny, nx))
        attrs = {PROJECTION_ATTR: geo.to_attrs(), "members": members, "yaw_pairs": estimates,
                 "yaw_sources": sources, "camera_matrix": k.tolist(), "hfov_deg": hfov, "objects": objects}
        return xr.Dataset(data, coords={"alpha": stacks[members[0]]["alpha"].values, "member": members,
                                        "channel": stacks[members[0]]["channel"].values}, attrs=json_attr(attrs))

    def summarize(self, ds, ctx):
        lines = [f"{ctx.group}: {ds.sizes['x']}×{ds.sizes['y']} wide image, {ds.sizes['alpha']} depths, "
                 f"{float((ds['coverage'].values == 0).mean()):.1%} gap"]
        for pair, src in zip(ds.attrs["yaw_pairs"], ds.attrs["yaw_sources"]):
            lines.append(f"  yaw {pair['pair'][0]} → {pair['pair'][1]}: {pair['yaw_deg']:+.3f}° ({src})")
        return lines


def _central_view(lf: xr.Dataset) -> np.ndarray:
    iu, iv = centre_view(lf)
    return np.asarray(lf["lf"].values[iu, iv], np.float32)


def _camera_matrix(views: xr.Dataset, stack: xr.Dataset, metadata, params: WideSceneParams, shape) -> np.ndarray:
    """K of the central view: metadata calibration, the capture's ground-truth central view, or focal_px."""
    cal = (metadata.get("calibration") or {}).get("camera_matrix")
    if cal is not None:
        return np.asarray(cal, float)
    for ds in (views, stack):
        cv = (ds.attrs.get("ground_truth") or {}).get("central_view")
        if cv:
            return np.array([[cv["fx"], 0, cv["cx"]], [0, cv["fy"], cv["cy"]], [0, 0, 1.0]])
    if params.focal_px is None:
        raise ValueError("no camera matrix: give metadata.calibration.camera_matrix or params.focal_px")
    _, ny, nx, _ = shape
    return np.array([[params.focal_px, 0, (nx - 1) / 2], [0, params.focal_px, (ny - 1) / 2], [0, 0, 1.0]])


def _one_camera(ks: dict, members: list[str], where: str) -> np.ndarray:
    """The captures' common camera matrix (they must agree within :data:`K_TOLERANCE`)."""
    ref = ks[members[0]]
    for m in members[1:]:
        if np.abs(ks[m] - ref).max() > K_TOLERANCE * ref[0, 0]:
            raise ValueError(f"{where}: capture {m!r} has another camera than {members[0]!r} "
                             f"(camera matrices {np.round(ks[m], 2).tolist()} vs {np.round(ref, 2).tolist()})")
    return ref


def _checked_yaw(metadata, member: str, where: str):
    """The capture's metadata with ``yaw_deg`` validated by :class:`StatedYaw` (finite, ±180°)."""
    value = metadata.get("yaw_deg")
    if value is None:
        return metadata
    try:
        StatedYaw(yaw_deg=value)
    except ValidationError as exc:
        raise ValueError(f"{where}: capture {member!r}: metadata.yaw_deg = {value!r}: "
                         f"{exc.errors()[0]['msg'].removeprefix('Value error, ')}") from None
    return metadata


def _check_stated_directions(members, stated, where: str) -> None:
    """Two captures stated in one direction (mod 360°) would be laid on top of each other."""
    seen: dict[float, str] = {}
    for m, yaw in zip(members, stated):
        if yaw is None:
            continue
        key = round(yaw % 360.0, 9) % 360.0
        if key in seen:
            raise ValueError(f"{where}: captures {seen[key]!r} and {m!r} are stated at one direction "
                             f"(metadata.yaw_deg / yaw_step_deg {yaw:g}°): each capture needs its own yaw")
        seen[key] = m


def _check_one_turn(members, yaws, sources, hfov: float, where: str) -> None:
    """The captures' yaws plus one view must fit in one turn of the cylinder."""
    span = float(np.max(yaws) - np.min(yaws)) + hfov
    if not span <= 360.0:
        listed = ", ".join(f"{m} {y:+.2f}°" for m, y in zip(members, yaws))
        raise ValueError(f"{where}: the yaws ({listed}; pairs {', '.join(sources)}) plus one view of {hfov:.1f}° span "
                         f"{span:.1f}°, more than one turn (360°) of the cylinder: check metadata.yaw_deg / yaw_step_deg")


def _stated_yaw(metadata, step: float | None, index: int, n: int) -> float | None:
    """The capture's ``metadata.yaw_deg``, else ``step`` × its place from the middle capture."""
    if metadata.get("yaw_deg") is not None:
        return float(metadata["yaw_deg"])
    if step is not None:
        return (index - (n - 1) // 2) * step
    return None


def _merge_alpha_maps(depth, members, yaws, k, geo, size, where, capture_maps) -> np.ndarray:
    """Each wide pixel takes the α of the capture that sees it most centrally (NaN in gaps)."""
    out = np.full((geo.height, geo.width), np.nan, np.float32)
    best = np.zeros((geo.height, geo.width), np.float32)
    for m, yaw in zip(members, yaws):
        ds = depth[m]
        if "alpha_map" not in ds:
            raise ValueError(f"{where}: capture {m!r}: input 'depth' has no 'alpha_map'")
        amap = np.asarray(ds["alpha_map"].values, np.float32)
        if amap.size == 0 or not np.isfinite(amap).all():
            raise ValueError(f"{where}: capture {m!r}: the α map of input 'depth' is empty or holds NaN/inf")
        mx, my, w = capture_maps(geo, yaw_deg=yaw, k=k, size=size, feather=1e9)
        xi = np.clip(np.round(mx).astype(int), 0, size[1] - 1)
        yi = np.clip(np.round(my).astype(int), 0, size[0] - 1)
        take = w > best
        out[take] = amap[yi[take], xi[take]]
        best = np.maximum(best, w)
    return out


def _objects(search, members, yaws, k, geo, capture_to_wide, size) -> list[dict]:
    """Objects in wide-image coordinates; one seen by several captures is taken from the most central."""
    if not search:
        return []
    found: dict[str, dict] = {}
    for m, yaw in zip(members, yaws):
        ds = search[m]
        for i, name in enumerate(ds["roi"].values):
            y0, y1, x0, x1 = (int(c) for c in ds["roi_bounds"].values[i])
            corners = np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]], float)
            w = capture_to_wide(corners, geo, yaw_deg=yaw, k=k)
            centrality = -abs((x0 + x1) / 2 - k[0, 2])
            entry = {"name": str(name), "member": m, "alpha": float(ds["alpha_refined"].values[i]),
                     "alpha_truth": float(ds["alpha_truth"].values[i]) if "alpha_truth" in ds else None,
                     "roi": [int(np.floor(w[:, 1].min())), int(np.ceil(w[:, 1].max())),
                             int(np.floor(w[:, 0].min())), int(np.ceil(w[:, 0].max()))],
                     "centrality": centrality}
            if name not in found or centrality > found[str(name)]["centrality"]:
                found[str(name)] = entry
    ordered = sorted(found.values(), key=lambda e: e["roi"][2])  # left to right
    return [{k_: v for k_, v in e.items() if k_ != "centrality"} for e in ordered]
