"""Kernel: write the offline viewer page — ``index.html``, ``viewer.js``, ``scene.js`` and the images.

The page uses only the browser's own APIs (Canvas 2D, WebGL 2, WebXR); ``viewer.js`` is this
project's code (``static/``). ``scene.js`` sets ``window.LFGRAPH_SCENE``: the depth images
(``levels``, each the scene refocused at one α, as ``data:`` URIs so that a page opened from
``file://`` may upload them as WebGL textures), the objects (ROI, α, the level showing them
sharp), the per-pixel α map (uint16, base64) and the projection used to wrap the scene on a
cylinder in VR. The same images are also written as ``level_NN.jpg`` for people.
"""

from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

PAGE = "index.html"
PROJECTIONS = ("pinhole", "cylinder")


@dataclass
class Level:
    """One depth image: the scene refocused at ``alpha`` (``(y, x, 3)`` uint8 sRGB)."""

    alpha: float
    image: np.ndarray
    label: str
    object: str | None = None


@dataclass
class SceneObject:
    """An object of the scene: its ROI ``[y0, y1, x0, x1]`` and best α (and distance if known)."""

    name: str
    roi: list[int]
    alpha: float
    distance_mm: float | None = None
    level: int = field(default=-1)


def _jpeg(image: np.ndarray, quality: int) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(image[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return buf.tobytes()


def _alpha_map_json(alpha_map: np.ndarray) -> dict:
    """uint16 little-endian, base64; 65535 marks a gap (NaN: no capture saw the pixel)."""
    finite = np.isfinite(alpha_map)
    lo, hi = float(np.min(alpha_map[finite])), float(np.max(alpha_map[finite]))
    scale = (hi - lo) / 65534 if hi > lo else 1.0
    q = np.where(finite, np.round((np.where(finite, alpha_map, lo) - lo) / scale), 65535).astype("<u2")
    return {"width": int(alpha_map.shape[1]), "height": int(alpha_map.shape[0]), "offset": lo, "scale": scale,
            "data": base64.b64encode(q.tobytes()).decode("ascii")}


@dataclass(frozen=True)
class Projection:
    """How scene columns map to azimuth when the page wraps the scene on a cylinder in VR.

    Attributes
    ----------
    kind : {"pinhole", "cylinder"}
        ``x = cx + f·tan θ`` (pinhole) or ``x = cx + f·θ`` (cylinder).
    focal_px : float
        Focal length in scene pixels (pinhole) or pixels per radian (cylinder).
    centre : (float, float), optional
        ``(cx, cy)`` of the optical axis; default the image centre.
    """

    kind: str
    focal_px: float
    centre: tuple[float, float] | None = None


def write_viewer(
    folder: Path,
    *,
    levels: list[Level],
    objects: list[SceneObject],
    alpha_map: np.ndarray | None,
    projection: Projection | str = "pinhole",
    title: str = "lfgraph scene",
    quality: int = 92,
    distance_model: dict | None = None,
    **deprecated,
) -> Path:
    """Write the viewer into ``folder`` and return the path of ``index.html``.

    Parameters
    ----------
    folder : pathlib.Path
        Output folder (created).
    levels : list of Level
        The depth images, all of one size; sorted by α here.
    objects : list of SceneObject
        Objects with ROIs in scene pixels; each is shown at its own level (``object`` name).
    alpha_map : numpy.ndarray or None
        ``(y, x)`` α per pixel (any size; scaled to the scene); NaN marks gaps.
    projection : Projection
        The scene's projection (kind, focal length, centre). Before :class:`Projection` it was
        the kind alone, with ``focal_px=`` and ``centre=``: still accepted for one release, with a
        ``DeprecationWarning``.
    title : str
    quality : int
        JPEG quality of the images.
    distance_model : dict, optional
        ``{a, b, z0_mm}`` of a depth calibration α(z) = a − b/(z − z0): the page then shows the
        distance of the α it refocuses on.
    """
    projection = _projection(projection, deprecated)
    if not levels:
        raise ValueError("no depth images to show")
    if projection.kind not in PROJECTIONS:
        raise ValueError(f"unknown projection {projection.kind!r} (choose from {list(PROJECTIONS)})")
    shape = levels[0].image.shape
    for lv in levels:
        if lv.image.shape != shape or lv.image.dtype != np.uint8 or lv.image.ndim != 3:
            raise ValueError(f"depth image {lv.label!r} is {lv.image.shape} {lv.image.dtype}, expected {shape} uint8")
    if alpha_map is not None and not np.isfinite(alpha_map).any():
        raise ValueError("the α map holds no finite value")
    height, width = shape[:2]
    levels = sorted(levels, key=lambda lv: lv.alpha)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    level_json = _write_levels(folder, levels, quality)
    cx, cy = projection.centre if projection.centre is not None else ((width - 1) / 2, (height - 1) / 2)
    scene = {"title": title, "width": width, "height": height, "levels": level_json,
             "objects": _objects_json(objects, levels),
             "projection": projection.kind, "focal_px": float(projection.focal_px), "cx": float(cx), "cy": float(cy),
             "alpha_map": _alpha_map_json(np.asarray(alpha_map, np.float64)) if alpha_map is not None else None,
             "start_level": int(np.argmin([abs(lv.alpha) for lv in levels])),
             "distance_model": ({k: float(distance_model[k]) for k in ("a", "b", "z0_mm")} if distance_model else None)}
    (folder / "scene.js").write_text("window.LFGRAPH_SCENE = " + json.dumps(scene) + ";\n", encoding="utf-8")
    static = resources.files("lfgraph_plugins.viewer") / "static"
    (folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding="utf-8")
    page = (static / "index.html").read_text(encoding="utf-8").replace("__TITLE__", html.escape(title))
    (folder / PAGE).write_text(page, encoding="utf-8")
    return folder / PAGE


def _projection(projection: Projection | str, deprecated: dict) -> Projection:
    """``projection``, or the one of the deprecated ``projection="kind", focal_px=…, centre=…``."""
    if isinstance(projection, Projection) and not deprecated:
        return projection
    import warnings

    unknown = sorted(set(deprecated) - {"focal_px", "centre"})
    if unknown or "focal_px" not in deprecated or isinstance(projection, Projection):
        raise TypeError(f"write_viewer(): pass projection=Projection(kind, focal_px, centre) "
                        f"(got projection={projection!r} and keywords {sorted(deprecated)})")
    warnings.warn("write_viewer() with projection='kind', focal_px= and centre= is deprecated (they go in the next "
                  "release): pass projection=Projection(kind, focal_px, centre)", DeprecationWarning, stacklevel=3)
    return Projection(str(projection), float(deprecated["focal_px"]), deprecated.get("centre"))


def _write_levels(folder: Path, levels: list[Level], quality: int) -> list[dict]:
    """Write each depth image as ``level_NN.jpg`` and return the levels' scene entries."""
    level_json = []
    for i, lv in enumerate(levels):
        data = _jpeg(lv.image, quality)
        name = f"level_{i:02d}.jpg"
        (folder / name).write_bytes(data)
        level_json.append({"alpha": float(lv.alpha), "label": lv.label, "object": lv.object, "file": name,
                           "src": "data:image/jpeg;base64," + base64.b64encode(data).decode("ascii")})
    return level_json


def _objects_json(objects: list[SceneObject], levels: list[Level]) -> list[dict]:
    """The objects' scene entries: each at its own level, else the level nearest its α."""
    by_object = {lv.object: i for i, lv in enumerate(levels) if lv.object}
    obj_json = []
    for obj in objects:
        if obj.name in by_object:
            level = by_object[obj.name]
        else:
            level = int(np.argmin([abs(lv.alpha - obj.alpha) for lv in levels]))
        obj_json.append({"name": obj.name, "roi": [int(c) for c in obj.roi], "alpha": float(obj.alpha),
                         "distance_mm": obj.distance_mm, "level": level})
    return obj_json
