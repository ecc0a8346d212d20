"""What an Illum metadata document says, in frozen models (for :mod:`.illum_metadata`'s writers).

* :class:`IllumRawFormat` — frame size and raw encoding (levels, bit packing, Bayer mosaic);
* :class:`IllumMla` — the sensor pixel pitch and the micro-lens array's pitch, rotation,
  scale, sensor offset and tiling;
* :class:`IllumLens` — the main lens's state (zoom and focus steps, focal length, f-number …);
* :class:`IllumShot` — the camera model, firmware, clock, exposure and colour matrix;
* :class:`IllumPictureSettings` — what only a picture has (white balance, ISO, exposure bias,
  focus setting, file name).

Each model's defaults are the Illum picture of imageio's LFR test; the white image of imageio's
test data (camera B5143909630) differs in its MLA, lens and shot: :data:`WHITE_IMAGE_MLA`,
:data:`WHITE_IMAGE_LENS` and :data:`WHITE_IMAGE_SHOT`. Units are the camera's: metres for
pitches and offsets, radians for the MLA rotation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

REAL_CCM = (2.4827811717987061, -1.1018080711364746, -0.38097298145294189, -0.36761483550071716,
            1.6667767763137817, -0.29916191101074219, -0.18722048401832581, -0.73317205905914307,
            1.9203925132751465)
ILLUM_MOSAIC = {"tile": "r,gr:gb,b", "upperLeftPixel": "gr"}


@dataclass(frozen=True)
class IllumRawFormat:
    """Frame size and raw encoding.

    Parameters
    ----------
    width, height : int
        Frame size in pixels.
    black, white : float or dict
        Levels, one number or per channel ``{r, gr, gb, b}``.
    bits : int
        Bits per packed pixel (10 for the Illum).
    mosaic : dict
        ``{"tile", "upperLeftPixel"}`` of the Bayer mosaic.
    """

    width: int = 7728
    height: int = 5368
    black: float | dict = 64
    white: float | dict = 1023
    bits: int = 10
    mosaic: dict = field(default_factory=lambda: dict(ILLUM_MOSAIC))


@dataclass(frozen=True)
class IllumMla:
    """Sensor pixel pitch and the micro-lens array (``devices.mla``).

    Parameters
    ----------
    pixel_pitch, lens_pitch : float
        Sensor pixel pitch and micro-lens pitch (m).
    mla_rotation : float
        MLA rotation (rad).
    mla_scale : (x, y)
        MLA scale factors.
    mla_sensor_offset : (x, y, z)
        MLA offset from the sensor centre (m); ``z`` is the MLA–sensor distance.
    mla_tiling : str
        ``devices.mla.tiling``.
    """

    pixel_pitch: float = 1.4e-06
    lens_pitch: float = 2e-05
    mla_rotation: float = -0.0005426123971119523
    mla_scale: Sequence[float] = (1.0, 1.0003429651260376)
    mla_sensor_offset: Sequence[float] = (8.421777725219726e-06, -9.545820355415345e-07, 3.7e-05)
    mla_tiling: str = "hexUniformRowMajor"


@dataclass(frozen=True)
class IllumLens:
    """The main lens's state (``devices.lens``).

    Parameters
    ----------
    zoom_step, focus_step : int
        ``zoomStep`` / ``focusStep``: the white-image database selects the nearest.
    focal_length : float
        Focal length (m).
    f_number : float
        Aperture f-number.
    exit_pupil_offset_z : float
        Exit pupil distance (m).
    optical_center_offset : (x, y)
        Optical centre offset (m).
    infinity_lambda : float
        ``infinityLambda``.
    """

    zoom_step: int = -297
    focus_step: int = 309
    focal_length: float = 0.024199465511189833
    f_number: float = 2.199776378914589
    exit_pupil_offset_z: float = 0.09728562164306641
    optical_center_offset: Sequence[float] = (1.48461913340725e-05, 3.083264164160937e-05)
    infinity_lambda: float = 33.89023289728373


@dataclass(frozen=True)
class IllumShot:
    """The camera and the moment of the shot.

    Parameters
    ----------
    model, firmware : str
        ``camera.model`` / ``camera.firmware``.
    zulu_time : str
        ``devices.clock.zuluTime``.
    exposure_duration : float
        Frame and pixel exposure (s).
    ccm : 9 floats
        Camera → sRGB colour matrix, row-major.
    """

    model: str = "ILLUM"
    firmware: str = "1.1.1 (23)"
    zulu_time: str = "2015-05-17T13:31:37.412Z"
    exposure_duration: float = 0.000784054514952004
    ccm: Sequence[float] = (2.2271547317504883, -1.055293321609497, -0.1718614399433136,
                            -0.4269128441810608, 1.7458617687225342, -0.3189488351345062,
                            -0.20497213304042816, -0.7469924688339233, 1.9519646167755127)


@dataclass(frozen=True)
class IllumPictureSettings:
    """What only a picture's metadata has.

    Parameters
    ----------
    white_balance : float or dict, optional
        AWB gain (``algorithms.awb.computed.gain`` and ``image.color.whiteBalanceGain``); default
        the real picture's ``r 1.3789, b 1.1485``.
    exposure_bias : float
        ``image.modulationExposureBias``.
    iso : int
        ``image.iso``.
    capture_lambda : float
        The focus setting (``settings.focus.captureLambda``).
    dcf_file : str
        ``picture.dcfFile``.
    """

    white_balance: float | dict | None = None
    exposure_bias: float = 0.2689966559410095
    iso: int = 80
    capture_lambda: float = -4.0
    dcf_file: str = "IMG_0813"


#: The MLA of the white image in imageio's test data.
WHITE_IMAGE_MLA = IllumMla(pixel_pitch=1.3999999737279722e-06, lens_pitch=1.9999999494757503e-05,
                           mla_rotation=-0.00055235880427062511, mla_scale=(1, 0.99998736381530762),
                           mla_sensor_offset=(-1.117852207244141e-05, -1.0289267038388061e-06, 4.0599999920232221e-05))
#: The lens state of that white image.
WHITE_IMAGE_LENS = IllumLens(zoom_step=-1040, focus_step=-300, focal_length=0.07759365439414978,
                             f_number=2.1110498905181885, exit_pupil_offset_z=0.046048875898122787,
                             optical_center_offset=(1.48461913340725e-05, 3.0832641641609371e-05), infinity_lambda=200)
#: The camera and shot of that white image.
WHITE_IMAGE_SHOT = IllumShot(model="B01", firmware="Lytro Lightfield Engine 21.000000, eb1d080eadee901d6d515ac4b3cff898df8b6c77",
                             zulu_time="2014-09-06T10_41_51", exposure_duration=0.0072242450714111329, ccm=REAL_CCM)
