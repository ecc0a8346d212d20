"""Metadata dicts shaped exactly like a real Lytro Illum's, for synthetic captures.

Three builders, every value a keyword parameter (defaults: the real camera B5143909630 of the
white image in imageio's test data and the Illum picture of imageio's LFR test):

* :func:`illum_white_image_metadata` — a white-image ``.TXT`` document, the same key structure
  as ``lenslet_whiteimage.TXT`` (``master.picture.frameArray[0].frame.{metadata,
  privateMetadata}``, ``image.rawDetails``, ``devices.{sensor, mla, lens}`` …).
* :func:`illum_picture_metadata` — the frame metadata of an ``.LFR`` (``metadataRef``):
  ``image.{pixelFormat, pixelPacking, mosaic, color}``, ``devices``, ``algorithms.awb`` …
* :func:`illum_private_metadata` — the private metadata (camera and sensor serials).

Synthetic camera, in short (``write_lfr`` from :mod:`~lfgraph_plugins.lytro.container`,
``write_white_image`` from :mod:`~lfgraph_plugins.lytro.white_db`)::

    md = illum_picture_metadata(width=w, height=h, zoom_step=z, focus_step=f, lens_pitch=…)
    write_lfr("x.LFR", metadata=md, raw=mosaic_uint16, private_metadata=illum_private_metadata(serial=s))
    write_white_image(folder, "white_z_f", image=white_uint16,
                      metadata=illum_white_image_metadata(serial=s, zoom_step=z, focus_step=f, …))

Geometry units are the camera's: metres for pitches and offsets, radians for the MLA rotation.
"""

from __future__ import annotations

from typing import Sequence

REAL_CCM = (2.4827811717987061, -1.1018080711364746, -0.38097298145294189, -0.36761483550071716,
            1.6667767763137817, -0.29916191101074219, -0.18722048401832581, -0.73317205905914307,
            1.9203925132751465)
ILLUM_MOSAIC = {"tile": "r,gr:gb,b", "upperLeftPixel": "gr"}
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


def illum_white_image_metadata(
    *,
    serial: str = "B5143909630",
    sensor_serial: str = "0x0c220593",
    width: int = 7728,
    height: int = 5368,
    zoom_step: int = -1040,
    focus_step: int = -300,
    black: float | dict = 64,
    white: float | dict = 1023,
    bits: int = 10,
    mosaic: dict = ILLUM_MOSAIC,
    pixel_pitch: float = 1.3999999737279722e-06,
    lens_pitch: float = 1.9999999494757503e-05,
    mla_rotation: float = -0.00055235880427062511,
    mla_scale: Sequence[float] = (1, 0.99998736381530762),
    mla_sensor_offset: Sequence[float] = (-1.117852207244141e-05, -1.0289267038388061e-06, 4.0599999920232221e-05),
    mla_tiling: str = "hexUniformRowMajor",
    focal_length: float = 0.07759365439414978,
    f_number: float = 2.1110498905181885,
    exit_pupil_offset_z: float = 0.046048875898122787,
    optical_center_offset: Sequence[float] = (1.48461913340725e-05, 3.0832641641609371e-05),
    infinity_lambda: float = 200,
    exposure_duration: float = 0.0072242450714111329,
    zulu_time: str = "2014-09-06T10_41_51",
    model: str = "B01",
    firmware: str = "Lytro Lightfield Engine 21.000000, eb1d080eadee901d6d515ac4b3cff898df8b6c77",
    ccm: Sequence[float] = REAL_CCM,
    derivations: Sequence[str] = (),
) -> dict:
    """Return a white-image metadata document shaped exactly like a real Illum ``.TXT``.

    Parameters
    ----------
    serial, sensor_serial : str, keyword-only
        Camera serial (``privateMetadata.camera.serialNumber``, the white-image database key)
        and sensor serial.
    width, height : int, keyword-only
        Frame size in pixels.
    zoom_step, focus_step : int, keyword-only
        ``devices.lens.zoomStep`` / ``focusStep``: the database selects the nearest.
    black, white : float or dict, keyword-only
        Levels, one number or per channel ``{r, gr, gb, b}``.
    bits, mosaic : keyword-only
        Packing (10 for the Illum) and ``{"tile", "upperLeftPixel"}``.
    pixel_pitch, lens_pitch, mla_rotation, mla_scale, mla_sensor_offset, mla_tiling : keyword-only
        Sensor pixel pitch (m), microlens pitch (m), MLA rotation (rad), scale ``(x, y)``,
        sensor offset ``(x, y, z)`` (m) and tiling.
    focal_length, f_number, exit_pupil_offset_z, optical_center_offset, infinity_lambda : keyword-only
        Main-lens state of the white image.
    exposure_duration, zulu_time, model, firmware, ccm, derivations : keyword-only
        The remaining values of the real file (``derivationArray`` lists ``derivations``).

    Returns
    -------
    dict
        ``{"master": {...}, "compressedFrame": {...}}`` with the real file's keys.
    """
    rgb = {"r": 1, "gr": 1, "gb": 1, "b": 1}
    metadata = {
        "camera": {"make": "Lytro, Inc.", "model": model, "firmware": firmware},
        "type": "lightField",
        "image": {
            "width": int(width), "height": int(height), "orientation": 1,
            "color": {"ccmRgbToSrgbArray": [float(c) for c in ccm], "gamma": 0.40000000000000002,
                      "applied": {}, "whiteBalanceGain": dict(rgb)},
            "modulationExposureBias": 0, "limitExposureBias": 0, "representation": "rawPacked",
            "rawDetails": {
                "pixelFormat": {"rightShift": 0, "black": _channels(black), "white": _channels(white)},
                "pixelPacking": {"endianness": "little", "bitsPerPixel": int(bits)},
                "mosaic": dict(mosaic),
            },
        },
        "devices": {
            "clock": {"zuluTime": zulu_time},
            "sensor": {
                "bitsPerPixel": int(bits), "mosaic": dict(mosaic), "pixelPitch": float(pixel_pitch), "iso": 100,
                "analogGain": dict(rgb),
                "normalizedResponses": [{"cct": 5100, "r": 0.77616631984710693, "gr": 1, "gb": 1,
                                         "b": 0.73449766635894775}],
            },
            "mla": {
                "config": "com.lytro.mla.3", "tiling": mla_tiling, "lensPitch": float(lens_pitch),
                "rotation": float(mla_rotation), "defectArray": [], "scaleFactor": _xyz(mla_scale, "xy"),
                "sensorOffset": _xyz(mla_sensor_offset, "xyz"),
            },
            "lens": {
                "exitPupilOffset": {"z": float(exit_pupil_offset_z)},
                "opticalCenterOffset": _xyz(optical_center_offset, "xy"),
                "focalLength": float(focal_length), "infinityLambda": infinity_lambda,
                "zoomStep": int(zoom_step), "focusStep": int(focus_step), "fNumber": float(f_number),
                "temperature": 31.1572265625, "temperatureAdc": 2712,
                "zoomStepperOffset": -1, "focusStepperOffset": -3,
            },
            "ndfilter": {"exposureBias": 0},
            "shutter": {"mechanism": "sensorOpenApertureClose", "frameExposureDuration": exposure_duration,
                        "pixelExposureDuration": exposure_duration},
            "soc": {"temperature": 36.065643310546875, "temperatureAdc": 3037},
            "accelerometer": {"sampleArray": [{"x": -0.019607843831181526, "y": 1.0196079015731812,
                                               "z": 0.047058824449777603, "time": 0}]},
        },
        "modes": {"creative": "auto", "manualControls": "auto", "exposureDurationMode": "auto",
                  "isoMode": "auto", "ndFilterMode": "auto", "exposureLock": "false"},
    }
    frame = {
        "frame": {"privateMetadata": {"camera": {"serialNumber": serial},
                                      "devices": {"sensor": {"sensorSerial": sensor_serial}}},
                  "metadata": metadata, "imageRef": "unknown"},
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


def illum_picture_metadata(
    *,
    width: int = 7728,
    height: int = 5368,
    zoom_step: int = -297,
    focus_step: int = 309,
    black: float | dict = 64,
    white: float | dict = 1023,
    bits: int = 10,
    mosaic: dict = ILLUM_MOSAIC,
    white_balance: float | dict = None,
    ccm: Sequence[float] = (2.2271547317504883, -1.055293321609497, -0.1718614399433136,
                            -0.4269128441810608, 1.7458617687225342, -0.3189488351345062,
                            -0.20497213304042816, -0.7469924688339233, 1.9519646167755127),
    exposure_bias: float = 0.2689966559410095,
    iso: int = 80,
    exposure_duration: float = 0.000784054514952004,
    pixel_pitch: float = 1.4e-06,
    lens_pitch: float = 2e-05,
    mla_rotation: float = -0.0005426123971119523,
    mla_scale: Sequence[float] = (1.0, 1.0003429651260376),
    mla_sensor_offset: Sequence[float] = (8.421777725219726e-06, -9.545820355415345e-07, 3.7e-05),
    mla_tiling: str = "hexUniformRowMajor",
    focal_length: float = 0.024199465511189833,
    f_number: float = 2.199776378914589,
    exit_pupil_offset_z: float = 0.09728562164306641,
    optical_center_offset: Sequence[float] = (1.48461913340725e-05, 3.083264164160937e-05),
    infinity_lambda: float = 33.89023289728373,
    capture_lambda: float = -4.0,
    zulu_time: str = "2015-05-17T13:31:37.412Z",
    model: str = "ILLUM",
    firmware: str = "1.1.1 (23)",
    dcf_file: str = "IMG_0813",
) -> dict:
    """Return LFR frame metadata (``metadataRef``) shaped like a real Illum picture's.

    Parameters mirror :func:`illum_white_image_metadata`; in addition ``white_balance`` is the
    AWB gain (``algorithms.awb.computed.gain`` and ``image.color.whiteBalanceGain``; default the
    real picture's ``r 1.3789, b 1.1485``), ``ccm`` the 9-value camera → sRGB matrix,
    ``exposure_bias`` ``image.modulationExposureBias``, ``capture_lambda`` the focus setting.

    Returns
    -------
    dict
    """
    if white_balance is None:
        white_balance = {"r": 1.378859281539917, "gr": 1.0, "gb": 1.0, "b": 1.1484659910202026}
    gain = _channels(white_balance)
    roi = [{"top": 0.0, "left": 0.0, "bottom": 1.0, "right": 1.0}]
    return {
        "image": {
            "width": int(width), "height": int(height), "orientation": 1,
            "modulationExposureBias": float(exposure_bias), "limitExposureBias": 0.0, "iso": int(iso),
            "originOnSensor": {"x": 0, "y": 0},
            "pixelPacking": {"bitsPerPixel": int(bits), "endianness": "little"},
            "pixelFormat": {"white": _channels(white), "black": _channels(black), "rightShift": 0},
            "mosaic": dict(mosaic),
            "color": {"whiteBalanceGain": dict(gain), "ccm": [float(c) for c in ccm]},
        },
        "generator": "lightning",
        "schema": PUBLIC_SCHEMA,
        "camera": {"make": "Lytro, Inc.", "model": model, "firmware": firmware},
        "devices": {
            "clock": {"zuluTime": zulu_time, "isTimeValid": True},
            "sensor": {
                "pixelPitch": float(pixel_pitch),
                "normalizedResponses": [{"b": 0.7344976663589478, "gb": 1.0, "cct": 5100, "gr": 1.0,
                                         "r": 0.7761663198471069}],
                "perCcm": [{"ccm": [float(c) for c in ccm], "cct": 6500.0}],
                "pixelWidth": int(width), "bitsPerPixel": int(bits), "mosaic": dict(mosaic),
                "pixelHeight": int(height), "baseIso": 80,
                "analogGain": {"gr": 1.0, "r": 1.0, "b": 1.0, "gb": 1.0},
            },
            "shutter": {"mechanism": "focalPlaneCurtain", "frameExposureDuration": exposure_duration,
                        "pixelExposureDuration": exposure_duration, "maxSyncSpeed": 0.004},
            "mla": {"config": "com.lytro.mla.3", "rotation": float(mla_rotation), "tiling": mla_tiling,
                    "scaleFactor": _xyz(mla_scale, "xy"), "lensPitch": float(lens_pitch),
                    "sensorOffset": _xyz(mla_sensor_offset, "xyz")},
            "lens": {"fNumber": float(f_number), "exitPupilOffset": {"z": float(exit_pupil_offset_z)},
                     "zoomStep": int(zoom_step), "focusStep": int(focus_step),
                     "opticalCenterOffset": _xyz(optical_center_offset, "xy"),
                     "focalLength": float(focal_length), "infinityLambda": float(infinity_lambda)},
            "battery": {"make": "Lytro", "chargeLevel": 8, "model": "B01-3760", "cycleCount": 5},
            "accelerometer": {"samples": [{"x": -0.3689117431640625, "y": 9.022918701171875, "time": 0.0,
                                           "z": -1.339324951171875}]},
        },
        "settings": {
            "exposure": {"bracketCount": 3, "compensation": 0.0, "mode": "program",
                         "meter": {"mode": "evaluative", "roiMode": "af", "roi": roi},
                         "bracketEnable": False, "bracketStep": 1.0, "bracketOffset": 0.0, "aeLock": False},
            "whiteBalance": {"tint": 0.0, "mode": "auto", "cct": 6199},
            "shutter": {"selfTimerEnable": False, "selfTimerDuration": 2.0, "driveMode": "single"},
            "focus": {"afActuationMode": "single", "mode": "auto", "ringLock": False, "bracketCount": 3,
                      "bracketEnable": False, "afDriveMode": "single", "bracketStep": 3.0,
                      "bracketOffset": 0.0, "roi": roi, "captureLambda": float(capture_lambda)},
            "zoom": {"ringLock": False},
            "flash": {"mode": "unknown", "exposureCompensation": 0.0, "zoomMode": "auto",
                      "curtainTriggerSync": "front", "afAssistMode": "auto"},
            "depth": {"assist": "on", "histogram": "on", "overlay": "on"},
        },
        "algorithms": {
            "awb": {"roi": "fullFrame", "computed": {"cct": 6199, "gain": dict(gain)}},
            "ae": {"computed": {"ev": 1.0}, "roi": "followAf", "mode": "live"},
            "af": {"computed": {"focusStep": int(focus_step)}, "roi": "focusRoi"},
        },
        "picture": {"totalFrames": 1, "frameIndex": 0, "dcfDirectory": "100PHOTO", "dcfFile": dcf_file},
    }


def illum_private_metadata(*, serial: str = "B5143909630", sensor_serial: str = "0C220593") -> dict:
    """Return LFR private metadata (``privateMetadataRef``): the camera and sensor serials."""
    return {"generator": "lightning", "schema": PRIVATE_SCHEMA,
            "devices": {"sensor": {"serialNumber": sensor_serial}},
            "camera": {"serialNumber": serial}}
