"""Metadata dicts shaped exactly like a real Lytro Illum's, for synthetic captures.

Three builders, their values in the frozen models of :mod:`~lfgraph_plugins.lytro.illum_models`
(defaults: the real camera B5143909630 of the white image in imageio's test data and the Illum
picture of imageio's LFR test):

* :func:`illum_white_image_metadata` — a white-image ``.TXT`` document, the same key structure
  as ``lenslet_whiteimage.TXT`` (``master.picture.frameArray[0].frame.{metadata,
  privateMetadata}``, ``image.rawDetails``, ``devices.{sensor, mla, lens}`` …).
* :func:`illum_picture_metadata` — the frame metadata of an ``.LFR`` (``metadataRef``):
  ``image.{pixelFormat, pixelPacking, mosaic, color}``, ``devices``, ``algorithms.awb`` …
* :func:`illum_private_metadata` — the private metadata (camera and sensor serials).

Synthetic camera, in short (``write_lfr`` from :mod:`~lfgraph_plugins.lytro.container`,
``write_white_image`` from :mod:`~lfgraph_plugins.lytro.white_db`)::

    raw = IllumRawFormat(width=w, height=h)
    md = illum_picture_metadata(raw=raw, lens=IllumLens(zoom_step=z, focus_step=f), mla=IllumMla(lens_pitch=…))
    write_lfr("x.LFR", metadata=md, raw=mosaic_uint16, private_metadata=illum_private_metadata(serial=s))
    write_white_image(folder, "white_z_f", image=white_uint16, metadata=illum_white_image_metadata(
        serial=s, raw=raw, lens=replace(WHITE_IMAGE_LENS, zoom_step=z, focus_step=f), …))

The builders' flat keywords of before (``width=, zoom_step=, lens_pitch=`` …: the models' field
names) still work for one release, with a ``DeprecationWarning``.
"""

from __future__ import annotations

from typing import Any, Sequence

from lfgraph_plugins.lytro.illum_models import (ILLUM_MOSAIC, REAL_CCM, WHITE_IMAGE_LENS, WHITE_IMAGE_MLA,
                                                WHITE_IMAGE_SHOT, IllumLens, IllumMla, IllumPictureSettings,
                                                IllumRawFormat, IllumShot)

__all__ = ["ILLUM_MOSAIC", "REAL_CCM", "illum_picture_metadata", "illum_private_metadata", "illum_white_image_metadata"]

PUBLIC_SCHEMA = "http://schema.lytro.com/lfp/lytro_illum_public/1.3.5/lytro_illum_public_schema.json"
PRIVATE_SCHEMA = "http://schema.lytro.com/lfp/lytro_illum_private/1.1.1/lytro_illum_private_schema.json"


def _channels(value) -> dict:
    """A per-channel dict from a number or an ``{r, gr, gb, b}`` mapping."""
    if isinstance(value, dict):
        return {c: value[c] for c in ("r", "gr", "gb", "b")}
    return {c: value for c in ("r", "gr", "gb", "b")}


def _xyz(v: Sequence[float], keys: str) -> dict:
    if len(v) != len(keys):
        raise ValueError(f"expected {len(keys)} values ({', '.join(keys)}), got {list(v)}")
    return {k: x for k, x in zip(keys, v)}


def _with_keywords(what: str, models: tuple, keywords: dict[str, Any]) -> tuple:
    """``models`` with the deprecated flat keywords applied (each to the model with that field)."""
    if not keywords:
        return models
    from lfgraph.core.deprecation import models_from_keywords

    names = ", ".join(type(m).__name__ for m in models)
    return models_from_keywords(keywords, models, what=what, stacklevel=4, instead=f"the models ({names})")


def illum_white_image_metadata(
    *,
    serial: str = "B5143909630",
    sensor_serial: str = "0x0c220593",
    raw: IllumRawFormat | None = None,
    mla: IllumMla = WHITE_IMAGE_MLA,
    lens: IllumLens = WHITE_IMAGE_LENS,
    shot: IllumShot = WHITE_IMAGE_SHOT,
    derivations: Sequence[str] = (),
    **keywords: Any,
) -> dict:
    """Return a white-image metadata document shaped exactly like a real Illum ``.TXT``.

    Parameters
    ----------
    serial, sensor_serial : str, keyword-only
        Camera serial (``privateMetadata.camera.serialNumber``, the white-image database key)
        and sensor serial.
    raw : IllumRawFormat, keyword-only, optional
        Frame size and raw encoding (default :class:`IllumRawFormat`).
    mla, lens, shot : IllumMla, IllumLens, IllumShot, keyword-only
        Micro-lens array, main-lens state and shot of the white image (default the real file's).
    derivations : sequence of str, keyword-only
        ``derivationArray``.
    **keywords
        Deprecated flat form: the models' field names (``width=, zoom_step=`` …).

    Returns
    -------
    dict
        ``{"master": {...}, "compressedFrame": {...}}`` with the real file's keys.
    """
    raw, mla, lens, shot = _with_keywords("illum_white_image_metadata", (raw or IllumRawFormat(), mla, lens, shot),
                                          keywords)
    frame = {
        "frame": {"privateMetadata": {"camera": {"serialNumber": serial},
                                      "devices": {"sensor": {"sensorSerial": sensor_serial}}},
                  "metadata": _white_frame_metadata(raw, mla, lens, shot), "imageRef": "unknown"},
        "parameters": {"vendorContent": {"com.lytro.tags": {"darkFrame": False, "modulationFrame": True}}},
    }
    return {
        "master": {
            "version": {"major": 1, "minor": 0, "provisionalDate": "2014-Sep-06"},
            "picture": {"viewArray": [], "accelerationArray": [], "frameArray": [frame],
                        "derivationArray": list(derivations)},
            "thumbnailArray": [],
        },
        "compressedFrame": {"metadata": {
            "ccmRgbToYuvArray": [0.30078125, 0.5859375, 0.11328125, -0.171875, -0.33203125, 0.51171875,
                                 0.51171875, -0.4296875, -0.08203125],
            "ccmYuvToRgbArray": [1, 0, 1.37109375, 1, -0.33984375, -0.69921875, 1, 1.73046875, 0],
            "representation": "jpeg", "demodulated": False}},
    }


def _white_frame_metadata(raw: IllumRawFormat, mla: IllumMla, lens: IllumLens, shot: IllumShot) -> dict:
    """``frame.metadata`` of a white-image document."""
    rgb = {"r": 1, "gr": 1, "gb": 1, "b": 1}
    return {
        "camera": {"make": "Lytro, Inc.", "model": shot.model, "firmware": shot.firmware},
        "type": "lightField",
        "image": {
            "width": int(raw.width), "height": int(raw.height), "orientation": 1,
            "color": {"ccmRgbToSrgbArray": [float(c) for c in shot.ccm], "gamma": 0.40000000000000002,
                      "applied": {}, "whiteBalanceGain": dict(rgb)},
            "modulationExposureBias": 0, "limitExposureBias": 0, "representation": "rawPacked",
            "rawDetails": {
                "pixelFormat": {"rightShift": 0, "black": _channels(raw.black), "white": _channels(raw.white)},
                "pixelPacking": {"endianness": "little", "bitsPerPixel": int(raw.bits)},
                "mosaic": dict(raw.mosaic),
            },
        },
        "devices": {
            "clock": {"zuluTime": shot.zulu_time},
            "sensor": {
                "bitsPerPixel": int(raw.bits), "mosaic": dict(raw.mosaic), "pixelPitch": float(mla.pixel_pitch),
                "iso": 100, "analogGain": dict(rgb),
                "normalizedResponses": [{"cct": 5100, "r": 0.77616631984710693, "gr": 1, "gb": 1,
                                         "b": 0.73449766635894775}],
            },
            "mla": {
                "config": "com.lytro.mla.3", "tiling": mla.mla_tiling, "lensPitch": float(mla.lens_pitch),
                "rotation": float(mla.mla_rotation), "defectArray": [], "scaleFactor": _xyz(mla.mla_scale, "xy"),
                "sensorOffset": _xyz(mla.mla_sensor_offset, "xyz"),
            },
            "lens": {
                "exitPupilOffset": {"z": float(lens.exit_pupil_offset_z)},
                "opticalCenterOffset": _xyz(lens.optical_center_offset, "xy"),
                "focalLength": float(lens.focal_length), "infinityLambda": lens.infinity_lambda,
                "zoomStep": int(lens.zoom_step), "focusStep": int(lens.focus_step), "fNumber": float(lens.f_number),
                "temperature": 31.1572265625, "temperatureAdc": 2712,
                "zoomStepperOffset": -1, "focusStepperOffset": -3,
            },
            "ndfilter": {"exposureBias": 0},
            "shutter": {"mechanism": "sensorOpenApertureClose", "frameExposureDuration": shot.exposure_duration,
                        "pixelExposureDuration": shot.exposure_duration},
            "soc": {"temperature": 36.065643310546875, "temperatureAdc": 3037},
            "accelerometer": {"sampleArray": [{"x": -0.019607843831181526, "y": 1.0196079015731812,
                                               "z": 0.047058824449777603, "time": 0}]},
        },
        "modes": {"creative": "auto", "manualControls": "auto", "exposureDurationMode": "auto",
                  "isoMode": "auto", "ndFilterMode": "auto", "exposureLock": "false"},
    }


def illum_picture_metadata(
    *,
    raw: IllumRawFormat | None = None,
    mla: IllumMla | None = None,
    lens: IllumLens | None = None,
    shot: IllumShot | None = None,
    settings: IllumPictureSettings | None = None,
    **keywords: Any,
) -> dict:
    """Return LFR frame metadata (``metadataRef``) shaped like a real Illum picture's.

    Parameters
    ----------
    raw, mla, lens, shot : keyword-only, optional
        :class:`IllumRawFormat`, :class:`IllumMla`, :class:`IllumLens` and :class:`IllumShot`
        (defaults: the real picture's).
    settings : IllumPictureSettings, keyword-only, optional
        White balance, ISO, exposure bias, focus setting and file name.
    **keywords
        Deprecated flat form: the models' field names (``width=, zoom_step=, iso=`` …).

    Returns
    -------
    dict
    """
    raw, mla, lens, shot, settings = _with_keywords(
        "illum_picture_metadata", (raw or IllumRawFormat(), mla or IllumMla(), lens or IllumLens(), shot or IllumShot(),
                                   settings or IllumPictureSettings()), keywords)
    white_balance = settings.white_balance
    if white_balance is None:
        white_balance = {"r": 1.378859281539917, "gr": 1.0, "gb": 1.0, "b": 1.1484659910202026}
    gain = _channels(white_balance)
    return {
        "image": {
            "width": int(raw.width), "height": int(raw.height), "orientation": 1,
            "modulationExposureBias": float(settings.exposure_bias), "limitExposureBias": 0.0,
            "iso": int(settings.iso), "originOnSensor": {"x": 0, "y": 0},
            "pixelPacking": {"bitsPerPixel": int(raw.bits), "endianness": "little"},
            "pixelFormat": {"white": _channels(raw.white), "black": _channels(raw.black), "rightShift": 0},
            "mosaic": dict(raw.mosaic),
            "color": {"whiteBalanceGain": dict(gain), "ccm": [float(c) for c in shot.ccm]},
        },
        "generator": "lightning",
        "schema": PUBLIC_SCHEMA,
        "camera": {"make": "Lytro, Inc.", "model": shot.model, "firmware": shot.firmware},
        "devices": _picture_devices(raw, mla, lens, shot),
        "settings": _picture_settings(settings),
        "algorithms": {
            "awb": {"roi": "fullFrame", "computed": {"cct": 6199, "gain": dict(gain)}},
            "ae": {"computed": {"ev": 1.0}, "roi": "followAf", "mode": "live"},
            "af": {"computed": {"focusStep": int(lens.focus_step)}, "roi": "focusRoi"},
        },
        "picture": {"totalFrames": 1, "frameIndex": 0, "dcfDirectory": "100PHOTO", "dcfFile": settings.dcf_file},
    }


def _picture_devices(raw: IllumRawFormat, mla: IllumMla, lens: IllumLens, shot: IllumShot) -> dict:
    """``devices`` of a picture's metadata."""
    return {
        "clock": {"zuluTime": shot.zulu_time, "isTimeValid": True},
        "sensor": {
            "pixelPitch": float(mla.pixel_pitch),
            "normalizedResponses": [{"b": 0.7344976663589478, "gb": 1.0, "cct": 5100, "gr": 1.0,
                                     "r": 0.7761663198471069}],
            "perCcm": [{"ccm": [float(c) for c in shot.ccm], "cct": 6500.0}],
            "pixelWidth": int(raw.width), "bitsPerPixel": int(raw.bits), "mosaic": dict(raw.mosaic),
            "pixelHeight": int(raw.height), "baseIso": 80,
            "analogGain": {"gr": 1.0, "r": 1.0, "b": 1.0, "gb": 1.0},
        },
        "shutter": {"mechanism": "focalPlaneCurtain", "frameExposureDuration": shot.exposure_duration,
                    "pixelExposureDuration": shot.exposure_duration, "maxSyncSpeed": 0.004},
        "mla": {"config": "com.lytro.mla.3", "rotation": float(mla.mla_rotation), "tiling": mla.mla_tiling,
                "scaleFactor": _xyz(mla.mla_scale, "xy"), "lensPitch": float(mla.lens_pitch),
                "sensorOffset": _xyz(mla.mla_sensor_offset, "xyz")},
        "lens": {"fNumber": float(lens.f_number), "exitPupilOffset": {"z": float(lens.exit_pupil_offset_z)},
                 "zoomStep": int(lens.zoom_step), "focusStep": int(lens.focus_step),
                 "opticalCenterOffset": _xyz(lens.optical_center_offset, "xy"),
                 "focalLength": float(lens.focal_length), "infinityLambda": float(lens.infinity_lambda)},
        "battery": {"make": "Lytro", "chargeLevel": 8, "model": "B01-3760", "cycleCount": 5},
        "accelerometer": {"samples": [{"x": -0.3689117431640625, "y": 9.022918701171875, "time": 0.0,
                                       "z": -1.339324951171875}]},
    }


def _picture_settings(settings: IllumPictureSettings) -> dict:
    """``settings`` of a picture's metadata."""
    roi = [{"top": 0.0, "left": 0.0, "bottom": 1.0, "right": 1.0}]
    return {
        "exposure": {"bracketCount": 3, "compensation": 0.0, "mode": "program",
                     "meter": {"mode": "evaluative", "roiMode": "af", "roi": roi},
                     "bracketEnable": False, "bracketStep": 1.0, "bracketOffset": 0.0, "aeLock": False},
        "whiteBalance": {"tint": 0.0, "mode": "auto", "cct": 6199},
        "shutter": {"selfTimerEnable": False, "selfTimerDuration": 2.0, "driveMode": "single"},
        "focus": {"afActuationMode": "single", "mode": "auto", "ringLock": False, "bracketCount": 3,
                  "bracketEnable": False, "afDriveMode": "single", "bracketStep": 3.0,
                  "bracketOffset": 0.0, "roi": roi, "captureLambda": float(settings.capture_lambda)},
        "zoom": {"ringLock": False},
        "flash": {"mode": "unknown", "exposureCompensation": 0.0, "zoomMode": "auto",
                  "curtainTriggerSync": "front", "afAssistMode": "auto"},
        "depth": {"assist": "on", "histogram": "on", "overlay": "on"},
    }


def illum_private_metadata(*, serial: str = "B5143909630", sensor_serial: str = "0C220593") -> dict:
    """Return LFR private metadata (``privateMetadataRef``): the camera and sensor serials."""
    return {"generator": "lightning", "schema": PRIVATE_SCHEMA,
            "devices": {"sensor": {"serialNumber": sensor_serial}},
            "camera": {"serialNumber": serial}}
