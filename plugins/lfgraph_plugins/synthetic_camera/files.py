"""Write a synthetic capture as a real camera would leave it: an Illum-layout ``.LFR``, a
white-image folder (``.RAW`` + ``.TXT``), and the ground truth beside them.

Folder layout::

    capture.LFR                 raw mosaic (10-bit packed) + Illum-shaped metadata / private metadata
    whiteimages/MOD_0000.RAW    white image, 10-bit packed
    whiteimages/MOD_0000.TXT    its metadata, shaped like the real lenslet_whiteimage.TXT
                                (same serial, zoomStep and focusStep as the capture)
    ground_truth.json           :func:`~.ideal.ground_truth` + seed and file names
    ideal_lf.npy                float32 (u, v, y, x, RGB) ideal light field (1.1 GB at full frame)
    ideal_weight.npy            float32 (u, v, y, x) its weight

The metadata come from :mod:`lfgraph_plugins.lytro.illum_metadata` filled with the camera's
values: pixel and lenslet pitch, MLA rotation / scale / offset and MLA–sensor distance
(``sensorOffset.z``), focal length, f-number, exit pupil (1000 m stands for "telecentric"),
channel responses (``normalizedResponses``) and white-balance gains ``1/response``; the colour
matrix is the identity (scene colours are camera RGB).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from lfgraph_plugins.synthetic_camera.bands import ProgressFn
from lfgraph_plugins.synthetic_camera.ideal import ideal_bands, ideal_light_field, ideal_weight
from lfgraph_plugins.synthetic_camera.optics import optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams
from lfgraph_plugins.synthetic_camera.render import render_bands, render_capture
from lfgraph_plugins.synthetic_camera.scene import resolve_scene

LFR_NAME = "capture.LFR"
WHITE_DIR = "whiteimages"
WHITE_NAME = "MOD_0000"
TELECENTRIC_EXIT_PUPIL = 1000.0
_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
_TIME = "2025-01-01T00:00:00.000Z"
_FIRMWARE = "lfgraph synthetic_camera 1"


def _common(camera: CameraParams, *, lens: Any, mla: Any) -> dict[str, Any]:
    """The raw format, MLA and lens models of both documents: ``lens`` / ``mla`` (the document's
    defaults) with the camera's values."""
    from lfgraph_plugins.lytro.illum_models import IllumRawFormat

    opt = optics(camera)
    e = opt.exit_pupil
    return dict(
        raw=IllumRawFormat(width=camera.width, height=camera.height, black=camera.black_level,
                           white=camera.white_level, bits=camera.bits),
        mla=replace(mla, pixel_pitch=camera.pixel_pitch_m, lens_pitch=camera.lens_pitch_m,
                    mla_rotation=camera.mla_rotation, mla_scale=(1.0, camera.mla_scale_y),
                    mla_sensor_offset=(*camera.mla_offset_m, camera.mla_sensor_distance_m)),
        lens=replace(lens, zoom_step=camera.zoom_step, focus_step=camera.focus_step,
                     focal_length=camera.focal_length_m, f_number=camera.f_number,
                     exit_pupil_offset_z=TELECENTRIC_EXIT_PUPIL if math.isinf(e) else e,
                     optical_center_offset=camera.optical_centre_offset_m))


def _responses(camera: CameraParams, sensor: dict) -> None:
    r, g, b = camera.channel_response
    sensor["normalizedResponses"] = [{"cct": 5100, "r": r / g, "gr": 1.0, "gb": 1.0, "b": b / g}]


def capture_metadata(camera: CameraParams) -> tuple[dict, dict]:
    """``(metadata, private_metadata)`` of the ``.LFR``, shaped like a real Illum picture's."""
    from lfgraph_plugins.lytro.illum_metadata import illum_picture_metadata, illum_private_metadata
    from lfgraph_plugins.lytro.illum_models import IllumLens, IllumMla, IllumPictureSettings, IllumShot

    r, g, b = camera.channel_response
    settings = IllumPictureSettings(white_balance={"r": g / r, "gr": 1.0, "gb": 1.0, "b": g / b}, exposure_bias=0.0,
                                    iso=100, dcf_file="IMG_SYNTH")
    md = illum_picture_metadata(**_common(camera, lens=IllumLens(), mla=IllumMla()), settings=settings,
                                shot=IllumShot(firmware=_FIRMWARE, zulu_time=_TIME, ccm=_IDENTITY))
    _responses(camera, md["devices"]["sensor"])
    return md, illum_private_metadata(serial=camera.serial, sensor_serial="SYNTH0001")


def white_metadata(camera: CameraParams) -> dict:
    """The white image's ``.TXT`` document, shaped like the real ``lenslet_whiteimage.TXT``."""
    from lfgraph_plugins.lytro.illum_metadata import illum_white_image_metadata
    from lfgraph_plugins.lytro.illum_models import WHITE_IMAGE_LENS, WHITE_IMAGE_MLA, WHITE_IMAGE_SHOT

    shot = replace(WHITE_IMAGE_SHOT, firmware=_FIRMWARE, zulu_time=_TIME[:19].replace(":", "_"))
    doc = illum_white_image_metadata(**_common(camera, lens=WHITE_IMAGE_LENS, mla=WHITE_IMAGE_MLA), shot=shot,
                                     serial=camera.serial, sensor_serial="0xSYNTH001")
    frame = doc["master"]["picture"]["frameArray"][0]["frame"]["metadata"]
    _responses(camera, frame["devices"]["sensor"])
    return doc


def write_synthetic_capture(folder: str | Path, camera: CameraParams, scene: SceneParams, *, seed: int = 0,
                            ideal_lf: bool = True, progress: ProgressFn | None = None) -> dict[str, Path]:
    """Render a capture and write it (see the module docstring for the layout).

    Parameters
    ----------
    folder : str or Path
        Output folder (created).
    camera, scene : CameraParams, SceneParams
        What to render.
    seed : int, keyword-only
        Noise seed.
    ideal_lf : bool, keyword-only
        Also write ``ideal_lf.npy`` and ``ideal_weight.npy`` (memory-mapped while written).
    progress : callable, keyword-only, optional
        ``progress(done, total)`` after each band the render and the ideal light field are
        computed in (one count over both).

    Returns
    -------
    dict
        Paths: ``lfr``, ``white_images`` (the folder), ``white_raw``, ``white_txt``,
        ``ground_truth`` and, with ``ideal_lf``, ``ideal_lf`` and ``ideal_weight``.
    """
    from lfgraph_plugins.lytro.container import write_lfr
    from lfgraph_plugins.lytro.white_db import write_white_image

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    opt = optics(camera)
    planes = resolve_scene(camera, scene, opt)
    n_render = render_bands(camera)
    total = n_render + (ideal_bands(camera) if ideal_lf else 0)
    report = None if progress is None else (lambda done, _: progress(done, total))
    raw, white, truth = render_capture(camera, scene, seed=seed, planes=planes, progress=report)
    md, private = capture_metadata(camera)
    paths = {"lfr": folder / LFR_NAME, "white_images": folder / WHITE_DIR}
    write_lfr(paths["lfr"], metadata=md, raw=raw, private_metadata=private)
    paths["white_raw"] = write_white_image(paths["white_images"], WHITE_NAME, image=white,
                                           metadata=white_metadata(camera))
    paths["white_txt"] = paths["white_raw"].with_suffix(".TXT")
    if ideal_lf:
        n = camera.decode.n_views
        shape = (n, n, *opt.decoded_shape)
        paths["ideal_lf"], paths["ideal_weight"] = folder / "ideal_lf.npy", folder / "ideal_weight.npy"
        lf = np.lib.format.open_memmap(paths["ideal_lf"], mode="w+", dtype=np.float32, shape=shape + (3,))
        ideal_light_field(camera, scene, out=lf, planes=planes, progress=progress, done=n_render, total=total)
        lf.flush()
        del lf
        np.save(paths["ideal_weight"], ideal_weight(camera))
    paths["ground_truth"] = folder / "ground_truth.json"
    doc = {**truth, "seed": int(seed),
           "files": {k: str(p.relative_to(folder)) for k, p in paths.items() if k != "ground_truth"}}
    paths["ground_truth"].write_text(json.dumps(doc, indent=1), encoding="utf-8")
    return paths
