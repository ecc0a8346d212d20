"""Parameter models of the synthetic plenoptic camera and of its scene.

Defaults are a Lytro Illum: sensor, MLA and levels from the real white-image metadata
(``lenslet_whiteimage.TXT``: 1.4 µm pixels, 20 µm hexagonal lenslets → 14.29 px, rotation
−5.5236e-4 rad, MLA–sensor distance 40.6 µm, black 64 / white 1023, GRBG, 10 bit) and the main
lens of the seed paper (f_M = 18.80 mm, F/2). Lengths are metres. See :mod:`.optics` for the
geometry these numbers feed.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from lfgraph import Params

Pos = Annotated[float, Field(gt=0)]
Pair = tuple[float, float]
RGBTriple = tuple[float, float, float]

#: Real Illum values (lenslet_whiteimage.TXT) used as defaults.
ILLUM_WIDTH, ILLUM_HEIGHT = 7728, 5368
ILLUM_PIXEL_PITCH = 1.3999999737279722e-06
ILLUM_LENS_PITCH = 1.9999999494757503e-05
ILLUM_ROTATION = -0.00055235880427062511
ILLUM_SCALE_Y = 0.99998736381530762
ILLUM_MLA_OFFSET = (-1.117852207244141e-05, -1.0289267038388061e-06)  # (x, y)
ILLUM_MLA_SENSOR_DISTANCE = 4.0599999920232221e-05
ILLUM_OPTICAL_CENTRE_OFFSET = (1.48461913340725e-05, 3.0832641641609371e-05)  # (x, y)
ILLUM_RESPONSE = (0.77616631984710693, 1.0, 0.73449766635894775)  # r, g, b (normalizedResponses)


class DecodeGrid(Params):
    """How the ideal (ground-truth) light field samples the lenslet image.

    Defaults follow lfgraph's decoder (``decode/resample.py`` and ``decode/dehex.py``): view
    ``(u, v)`` is the sample at grid-frame offset ``(u·step_y, v·step_x)`` raw pixels from the
    lenslet centre with ``step_x = pitch_x / (n_views + 1)`` and ``step_y = step_x · pitch_y /
    (pitch_x·√3/2)``; spatial pixel ``(y, x)`` sits at grid-frame ``(x·spacing, y·spacing)`` from
    lenslet (0, 0) with ``spacing = pitch_y`` (square, de-hexed pixels; ``ceil(n_cols·pitch_x /
    pitch_y)`` columns).
    """

    n_views: Annotated[int, Field(ge=1, le=63)] = 15
    view_step_px: Annotated[float, Field(gt=0)] | None = None
    spacing_px: Annotated[float, Field(gt=0)] | None = None


#: The Illum's three main-lens focal lengths of the seed paper's Table 5 (zoom presets), metres.
ILLUM_FOCAL_PRESETS_M = {"9.40mm": 0.0094, "18.80mm": 0.0188, "28.21mm": 0.02821}
FocalPreset = Literal["9.40mm", "18.80mm", "28.21mm"]


class CameraParams(Params):
    """A thin-lens plenoptic 1.0 camera (see :mod:`.optics`).

    ``focal_preset`` picks one of the Illum zooms of Table 5 (``9.40mm``, ``18.80mm``,
    ``28.21mm``) and sets ``focal_length_m``. ``distortion`` is Brown's radial ``(k1, k2)`` of the
    main lens in the central view's focal-normalised coordinates (what a calibration estimates;
    see :mod:`.pinhole`). ``yaw_deg`` turns the camera about the vertical axis through the
    central view's projection centre (positive: to the right, as seen from behind the camera):
    the scene is given in the world frame, the camera's frame at yaw 0.

    ``exit_pupil_distance_m`` ``None`` puts the aperture stop in the lens' front focal plane
    (image-space telecentric: the micro-image centres are the lenslet centres, as decoders
    assume); a number places the exit pupil that far in front of the MLA (≥ the lens–MLA
    distance), e.g. the real Illum's 0.046 m, and the micro-images then spread by
    ``1 + L_m/E``.
    """

    width: Annotated[int, Field(ge=16)] = ILLUM_WIDTH
    height: Annotated[int, Field(ge=16)] = ILLUM_HEIGHT
    pixel_pitch_m: Pos = ILLUM_PIXEL_PITCH
    focal_length_m: Pos = 0.0188
    focal_preset: Annotated[FocalPreset | None, Field(description="Illum zoom of Table 5; sets focal_length_m")] = None
    distortion: Annotated[tuple[float, float], Field(
        description="Brown radial (k1, k2) of the main lens, central view's focal-normalised coordinates")] = (0.0, 0.0)
    yaw_deg: Annotated[float, Field(ge=-180, le=180, description="camera yaw about the vertical axis, degrees")] = 0.0
    focus_distance_m: Pos = 0.25
    f_number: Pos = 2.0
    exit_pupil_distance_m: Pos | None = None
    optical_centre_offset_m: Pair = ILLUM_OPTICAL_CENTRE_OFFSET
    lens_pitch_m: Pos = ILLUM_LENS_PITCH
    mla_sensor_distance_m: Pos = ILLUM_MLA_SENSOR_DISTANCE
    mla_rotation: Annotated[float, Field(ge=-0.1, le=0.1)] = ILLUM_ROTATION
    mla_scale_y: Annotated[float, Field(gt=0.9, lt=1.1)] = ILLUM_SCALE_Y
    mla_offset_m: Pair = ILLUM_MLA_OFFSET
    hex_shift: Literal[0.5, -0.5] = 0.5
    bayer: Literal["GRBG"] = "GRBG"
    bits: Literal[10] = 10
    black_level: Annotated[int, Field(ge=0)] = 64
    white_level: Annotated[int, Field(ge=1)] = 1023
    channel_response: RGBTriple = ILLUM_RESPONSE
    exposure: Annotated[float, Field(gt=0, le=1)] = 0.8
    white_exposure: Annotated[float, Field(gt=0, le=1)] = 0.8
    noise: bool = True
    white_noise: bool = False
    full_well_e: Pos = 4500.0
    read_noise_e: Annotated[float, Field(ge=0)] = 3.0
    supersample: Annotated[int, Field(ge=1, le=4)] = 2
    band_rows: Annotated[int, Field(ge=2, le=4096)] = 48
    threads: Annotated[int, Field(ge=1, le=64)] = 2
    serial: str = "SYNTH-ILLUM-0001"
    zoom_step: int = -1040
    focus_step: int = -300
    decode: DecodeGrid = DecodeGrid()

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data):
        if isinstance(data, dict) and data.get("focal_preset") in ILLUM_FOCAL_PRESETS_M:
            f = ILLUM_FOCAL_PRESETS_M[data["focal_preset"]]
            given = data.get("focal_length_m")
            if given is not None and abs(float(given) - f) > 1e-12:
                raise ValueError(f"focal_preset {data['focal_preset']} sets focal_length_m = {f}; "
                                 f"focal_length_m {given} contradicts it (give one of them)")
            data = {**data, "focal_length_m": f}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> "CameraParams":
        f, z = self.focal_length_m, self.focus_distance_m
        k1, k2 = self.distortion
        if not (abs(k1) < 10 and abs(k2) < 100):
            raise ValueError(f"distortion (k1, k2) = {self.distortion}: coefficients this large fold the image")
        if z <= f * 1.001:
            raise ValueError(f"focus_distance_m ({z:g} m) must exceed the focal length ({f:g} m): "
                             "a thin lens cannot focus on a plane at or inside its focal length")
        if self.width % 2 or self.height % 2:
            raise ValueError(f"sensor {self.width}×{self.height}: width and height must be even "
                             "(whole 2×2 Bayer tiles)")
        if (self.width * self.height) % 4:
            raise ValueError(f"sensor {self.width}×{self.height}: the pixel count must be a multiple "
                             "of 4 (10-bit packing)")
        if not self.black_level < self.white_level <= (1 << self.bits) - 1:
            raise ValueError(f"levels black {self.black_level} / white {self.white_level} must satisfy "
                             f"black < white ≤ {(1 << self.bits) - 1} for {self.bits}-bit raw")
        pitch_px = self.lens_pitch_m / self.pixel_pitch_m
        if pitch_px < 4:
            raise ValueError(f"lens_pitch_m / pixel_pitch_m = {pitch_px:.2f} px: a lenslet must cover "
                             "at least 4 pixels")
        if self.width < 3 * pitch_px or self.height < 3 * pitch_px:
            raise ValueError(f"sensor {self.width}×{self.height} px is too small for "
                             f"{pitch_px:.2f}-px lenslets (need ≥ 3 lenslets each way)")
        if any(r <= 0 for r in self.channel_response):
            raise ValueError(f"channel_response {self.channel_response} must be positive")
        if self.exit_pupil_distance_m is not None:
            lm = f * z / (z - f)
            if self.exit_pupil_distance_m < lm * (1 - 1e-9):
                raise ValueError(f"exit_pupil_distance_m ({self.exit_pupil_distance_m:g} m) must be at "
                                 f"least the lens–MLA distance ({lm:.6g} m): the aperture stop must lie "
                                 "in front of the lens (None = front focal plane, telecentric)")
        return self


TextureKind = Literal["noise", "text", "checker", "dot", "uniform", "checkerboard", "edge"]


class TextureSpec(Params):
    """A deterministic band-limited texture (see :mod:`.textures`).

    ``feature_m`` is the size of its features (blob, stroke, square, dot radius) in metres on
    the object; ``None`` means 3 decoded-view pixels at the object's distance.
    """

    kind: TextureKind = "noise"
    seed: Annotated[int, Field(ge=0)] = 0
    feature_m: Pos | None = None
    contrast: Annotated[float, Field(ge=0, le=1)] = 0.8
    colour: RGBTriple = (0.8, 0.8, 0.8)
    squares: Annotated[tuple[int, int], Field(description="checkerboard: squares (cols, rows); 9 × 7 has 8 × 6 "
                                                          "inner corners")] = (9, 7)
    margin: Annotated[float, Field(ge=0.25, le=4, description="checkerboard: white border, in squares")] = 0.75

    @model_validator(mode="after")
    def _colour(self) -> "TextureSpec":
        if any(not 0 <= c <= 1 for c in self.colour):
            raise ValueError(f"texture colour {self.colour} must lie in [0, 1] (linear reflectance)")
        return self


class PlaneObject(Params):
    """A textured rectangle, fronto-parallel or posed.

    ``centre_m`` / ``size_m`` are ``(x, y)`` in the scene plane, x to the right and y down as seen
    in the decoded views, origin on the optical axis; ``distance_m`` is the centre's distance in
    front of the main lens. ``rotation_deg = (rx, ry, rz)`` turns the rectangle about its centre:
    ``R = Rz(rz)·Ry(ry)·Rx(rx)`` maps its local axes (x right, y down, normal away from the
    camera) to the camera's; rx tilts it about the horizontal axis, ry about the vertical one, rz
    rolls it in its plane. ``size_m`` ``None`` is 0.03 × 0.03 m, or for a ``checkerboard``
    texture of square ``feature_m`` the board with its margin ((9 + 1.5) × 20 mm by (7 + 1.5) ×
    20 mm by default).
    """

    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
    distance_m: Pos
    centre_m: Pair = (0.0, 0.0)
    size_m: tuple[Pos, Pos] | None = None
    rotation_deg: Annotated[tuple[float, float, float], Field(
        description="(rx, ry, rz) about the object's centre, R = Rz Ry Rx; (0, 0, 0) fronto-parallel")] = (0.0, 0.0, 0.0)
    texture: TextureSpec = TextureSpec()

    @model_validator(mode="after")
    def _board(self) -> "PlaneObject":
        if self.texture.kind == "checkerboard" and self.texture.feature_m is None:
            raise ValueError(f"object {self.name!r}: a checkerboard texture needs feature_m (the square size, m)")
        if any(abs(a) >= 89 for a in self.rotation_deg[:2]):
            raise ValueError(f"object {self.name!r}: tilts {self.rotation_deg[:2]} must stay below 89° "
                             "(the board would be seen edge-on)")
        return self

    @property
    def posed(self) -> bool:
        return any(a != 0 for a in self.rotation_deg)

    def extent_m(self) -> tuple[float, float]:
        """``size_m`` or its default (see the class docstring)."""
        if self.size_m is not None:
            return self.size_m
        if self.texture.kind == "checkerboard":
            sq, (c, r), m = self.texture.feature_m, self.texture.squares, self.texture.margin
            return ((c + 2 * m) * sq, (r + 2 * m) * sq)
        return (0.03, 0.03)


class Background(Params):
    """An infinite textured plane behind every object."""

    distance_m: Pos = 0.45
    texture: TextureSpec = TextureSpec(kind="noise", seed=99, contrast=0.5, colour=(0.45, 0.5, 0.55))


class SceneParams(Params):
    """Objects before a background plane.

    ``objects`` ``None`` is the seed paper's scene fitted to the camera's field of view: three
    objects side by side at 0.20, 0.25 and 0.30 m (``lion``, ``rhino``, ``bear``; see
    :func:`lfgraph_plugins.synthetic_camera.scene.default_objects`). ``[]`` is the background
    alone.
    """

    objects: list[PlaneObject] | None = None
    background: Background | None = Background()

    @model_validator(mode="after")
    def _depths(self) -> "SceneParams":
        objs = self.objects or []
        names = [o.name for o in objs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"scene object names must be unique: {', '.join(dup)} repeated")
        if "background" in names:
            raise ValueError("'background' is reserved for the background plane; rename the object")
        if self.background is not None:
            for o in objs:
                if o.distance_m >= self.background.distance_m:
                    raise ValueError(f"object {o.name!r} at {o.distance_m:g} m is not in front of the "
                                     f"background plane at {self.background.distance_m:g} m")
        return self
