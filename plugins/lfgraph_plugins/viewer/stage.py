"""Stage ``vr-viewer``: an offline click-to-refocus page (with WebXR) of a scene's depth images."""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import FOCAL_STACK_VAR, json_attr

#: Horizontal field of view assumed when neither params nor the input's attrs give one: the
#: Lytro Illum's at f_M = 18.8 mm (seed paper eq. 28 gives 36.67° on the diagonal).
DEFAULT_HFOV_DEG = 30.4
#: attrs key an input may carry to say how its columns map to azimuth (a merged wide scene).
PROJECTION_ATTR = "viewer_projection"


class VrViewerParams(Params):
    title: str | None = Field(default=None, description="page title (default: the capture name)")
    hfov_deg: Annotated[float, Field(gt=0, lt=180)] | None = Field(
        default=None, description=f"horizontal FOV of a single capture (default attrs or {DEFAULT_HFOV_DEG}°)"
    )
    exposure: Annotated[float, Field(gt=0)] = Field(default=1.0, description="multiplier before sRGB encoding")
    quality: Annotated[int, Field(ge=50, le=100)] = Field(default=92, description="JPEG quality of the images")
    objects_from: Literal["search", "none"] = Field(
        default="search", description="take objects (ROI, α, refocused image) from the 'search' input"
    )


class VrViewer(Stage):
    id = "vr-viewer"
    version = "1"
    metadata_keys = ("ground_truth",)
    description = (
        "Offline index.html (Canvas/WebGL/WebXR, no remote URL) of the depth images: click to "
        "refocus on the object there (its ROI) or the α map's depth; ←/→ pan, +/− step; Enter VR "
        "puts the scene on a cylinder around the user, select refocuses."
    )
    Params = VrViewerParams
    inputs = ("images",)
    optional_inputs = ("depth", "search")
    outputs = {"level_alpha": ("level",)}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.export.png import encode  # kernels load when the stage runs
        from lfgraph_plugins.viewer.page import Level, Projection, SceneObject, write_viewer

        where = f"vr-viewer on capture {ctx.capture!r}"
        images = inputs["images"]
        source = _describe("images", images, ctx)
        if FOCAL_STACK_VAR not in images or images[FOCAL_STACK_VAR].sizes.get("alpha", 0) == 0:
            raise ValueError(
                f"{where}: {source} holds no depth images (needs variable {FOCAL_STACK_VAR!r} over 'alpha', "
                f"has {sorted(images.data_vars)}); connect a focal-stack or merged-scene node"
            )
        stack = np.asarray(images[FOCAL_STACK_VAR].values, np.float32)
        alphas = np.asarray(images["alpha"].values, float)
        _check_levels(stack, alphas, f"{where}: {source}")
        ny, nx = stack.shape[1:3]
        levels = [Level(alpha=float(a), image=_rgb(encode(img, exposure=params.exposure)), label=f"α {a:+.2f}")
                  for a, img in zip(alphas, stack)]
        objects: list[SceneObject] = []
        search = inputs.get("search")
        if search is not None and params.objects_from == "search":
            truth = {**(search.attrs.get("ground_truth") or {}).get("objects", {}),
                     **(ctx.metadata.get("ground_truth") or {}).get("objects", {})}
            for i, name in enumerate(search["roi"].values):
                name = str(name)
                alpha = float(search["alpha_refined"].values[i])
                roi = [int(c) for c in search["roi_bounds"].values[i]]
                dist = (float(search["distance_mm"].values[i]) if "distance_mm" in search  # calibrated α(z)
                        else truth.get(name, {}).get("distance_mm"))
                objects.append(SceneObject(name=name, roi=roi, alpha=alpha,
                                           distance_mm=float(dist) if dist is not None else None))
                if "refocused" in search and search["refocused"].shape[1:3] == (ny, nx):
                    img = _rgb(encode(search["refocused"].values[i], exposure=params.exposure))
                    levels.append(Level(alpha=alpha, image=img, label=f"{name} α {alpha:+.3f}", object=name))
        if not objects and params.objects_from == "search":
            for o in images.attrs.get("objects") or []:  # a merged wide scene carries its objects
                objects.append(SceneObject(name=str(o["name"]), roi=[int(c) for c in o["roi"]], alpha=float(o["alpha"]),
                                           distance_mm=o.get("distance_mm")))
        alpha_map = None
        depth = inputs.get("depth")
        if depth is not None:
            dsource = _describe("depth", depth, ctx)
            if "alpha_map" not in depth:
                raise ValueError(f"{where}: {dsource} has no variable 'alpha_map' (has {sorted(depth.data_vars)})")
            alpha_map = np.asarray(depth["alpha_map"].values, float)
            if alpha_map.size == 0:
                raise ValueError(f"{where}: the α map of {dsource} is empty")
            gaps = np.asarray(depth["coverage"].values) == 0 if "coverage" in depth else np.zeros(alpha_map.shape, bool)
            if gaps.all():
                raise ValueError(f"{where}: the α map of {dsource} covers no pixel")
            bad = int((~np.isfinite(alpha_map) & ~gaps).sum())
            if bad:
                raise ValueError(f"{where}: the α map of {dsource} holds {bad} NaN/inf pixels")
        model = ((depth.attrs.get("depth_map") or {}).get("distance_model") if depth is not None else None)
        proj = images.attrs.get(PROJECTION_ATTR) or {}
        if proj:
            projection, focal, centre = proj["projection"], float(proj["focal_px"]), tuple(proj["centre"])
        else:
            hfov = params.hfov_deg or images.attrs.get("hfov_deg") or DEFAULT_HFOV_DEG
            projection, focal, centre = "pinhole", (nx / 2) / math.tan(math.radians(hfov) / 2), None
        page = write_viewer(ctx.artifact_dir, levels=levels, objects=objects, alpha_map=alpha_map,
                            projection=Projection(projection, focal, centre), title=params.title or ctx.capture,
                            quality=params.quality, distance_model=model)
        return xr.Dataset({"level_alpha": (("level",), np.array(sorted(lv.alpha for lv in levels)))},
                          attrs=json_attr({"page": page.name, "objects": [o.name for o in objects],
                                           "projection": projection, "focal_px": focal}))

    def summarize(self, ds, ctx):
        return [f"{ctx.capture}: viewer {ctx.artifact_dir / ds.attrs['page']} ({ds.sizes['level']} depth images)"]


def _describe(name: str, ds: xr.Dataset, ctx) -> str:
    """``input 'depth' (the depth-map store of capture 'x')`` — which store a message is about."""
    stage = ds.attrs.get("lfgraph:stage")
    return f"input {name!r} (the {stage} store of {ctx.capture!r})" if stage else f"input {name!r} of {ctx.capture!r}"


def _check_levels(stack: np.ndarray, alphas: np.ndarray, what: str) -> None:
    """Every depth image finite and at a finite α, else a ValueError naming the levels."""
    bad_alpha = np.flatnonzero(~np.isfinite(alphas))
    if bad_alpha.size:
        raise ValueError(f"{what}: coordinate 'alpha' is NaN/inf at level(s) {bad_alpha.tolist()} of "
                         f"{alphas.size}: each depth image needs the α it is refocused at")
    bad = (~np.isfinite(stack)).reshape(*stack.shape[:3], -1).any(axis=-1).sum(axis=(1, 2))  # pixels per level
    if bad.any():
        where = ", ".join(f"α {alphas[i]:+.3f} ({int(bad[i])} px)" for i in np.flatnonzero(bad)[:5])
        more = f" and {int((bad > 0).sum()) - 5} more" if (bad > 0).sum() > 5 else ""
        raise ValueError(f"{what}: depth images hold NaN/inf pixels at {where}{more} "
                         f"(of {len(stack)} levels); a merged scene's gaps must be 0 with coverage 0")


def _rgb(img: np.ndarray) -> np.ndarray:
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[-1] == 1:
        img = np.repeat(img, 3, axis=-1)
    return img[..., :3]
