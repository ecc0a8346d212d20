"""Lenslet decoding: raw plenoptic-1.0 image + lenslet grid → light field ``lf(u, v, y, x, channel)``.

Kernels, one algorithm per module (all pure numpy / OpenCV):

* :mod:`.demosaic` — Bayer GRBG / BGGR / RGGB / GBRG → RGB (``demosaic``, ``mosaic_rgb``);
* :mod:`.devignette` — dark / black removal, level normalisation, ÷ white image, white weight;
* :mod:`.resample` — rotation + scale so lenslet centres fall on an integer grid (one remap);
* :mod:`.slice` — lenslet mosaic → views, circular aperture mask;
* :mod:`.dehex` — hexagonal row shift and pixel squaring by 1-D interpolation along rows;
* :mod:`.pipeline` — :func:`decode_lenslet`, the composition with per-step timings, told by the
  frozen models of :mod:`.models` (``LensletGeometry``, ``RawLevels``, ``DecodeOptions``);
* :mod:`.contact` — :func:`contact_sheet` PNGs of the views;
* :mod:`.synthetic` — synthetic lenslet images with known views (tests, benchmarks).

Stage ``lenslet-decode`` (:mod:`.stage`) and reader ``lenslet-camera`` (:mod:`.camera`). The
decode checks (stages ``lenslet-naive-compare`` and ``contact-sheet``) are the
:mod:`lfgraph_plugins.decode_check` plugin, which builds on this one.

Orientation and sign
--------------------
``u`` is the sample row **top → bottom within the micro-image** and ``v`` the column left →
right, in the raw image's orientation (de-rotated to the grid frame); ``y`` / ``x`` index lenslet
rows / (de-hexed) columns. This is LFToolbox's order (its ``j, i`` are taken straight from the
sliced patch). In a plenoptic 1.0 camera a micro-lens images the main-lens aperture inverted,
so view ``u < 0`` (top of the micro-image) sees the scene through the **bottom** of the main
aperture. With α the shift per unit view offset of :mod:`lfgraph.model` (view ``(u, v)`` sampled
at ``(y + α·u, x + α·v)``, in output pixels):

* α = 0 refocuses on the plane conjugate to the micro-lens array (the captured focus);
* α < 0 for scene points **nearer** than that plane (their image forms behind the MLA),
  α > 0 for points **farther** away (image in front of the MLA);
* thin-lens geometry gives, for a point imaged at distance ``z_i`` behind the main lens with
  the MLA at ``D`` and a view step of ``s`` raw pixels (micro-lens to sensor distance ``L``):
  ``α ≈ (s·D / (L·p_y)) · (D/z_i − 1)`` output pixels per view, with ``p_y`` the output pixel
  pitch in raw pixels — so α grows monotonically with the scene distance.
"""

from lfgraph import hookimpl

__all__ = ["DecodeOptions", "LensletGeometry", "RawLevels", "contact_sheet", "decode_lenslet"]


def __getattr__(name):
    # The kernels (OpenCV, SciPy) load on first use, not when the plugin registers.
    if name == "contact_sheet":
        from lfgraph_plugins.decode.contact import contact_sheet

        return contact_sheet
    if name == "decode_lenslet":
        from lfgraph_plugins.decode.pipeline import decode_lenslet

        return decode_lenslet
    if name in ("DecodeOptions", "LensletGeometry", "RawLevels"):
        from lfgraph_plugins.decode import models

        return getattr(models, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@hookimpl
def lfgraph_register_stages(register):
    from lfgraph_plugins.decode.stage import LensletDecode

    register(LensletDecode)


@hookimpl
def lfgraph_register_readers(register):
    from lfgraph_plugins.decode.camera import LensletCamera

    register(LensletCamera)
