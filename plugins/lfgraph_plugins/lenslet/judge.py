"""Kernel: judge an estimated lenslet grid against the capture's metadata and its own fit.

A grid estimated from a white image is reliable; one estimated from the scene itself (no white
image) can lock onto the scene's texture instead of the lenslets (the synthetic Illum crop gives
a 8.9 px / 30° lattice with a 21.6 px RMS residual where the lenslets are 14.29 px / −0.03°).
Decoding such a grid writes garbage views, so the estimate is checked before anything is written:

* when the capture's metadata give the lenslet pitch (``lenslet_hint["pitch"]``, the
  nearest-neighbour distance ``lensPitch / pixelPitch``), the estimated pitch must agree within
  :attr:`GridLimits.pitch_rel`;
* when they give the MLA rotation, the estimated rotation must agree within
  :attr:`GridLimits.rotation_deg` (modulo the lattice's symmetry: 60° hex, 90° square);
* always, the RMS residual of the regular fit must be below :attr:`GridLimits.residual_rel`
  of the pitch (a tenth of it is already flagged as "distorted"; a quarter means the regular
  grid does not describe the spots at all).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from lfgraph.errors import InputError


class GridEvidenceError(InputError):
    """The estimated lenslet grid disagrees with the metadata or fits its spots too poorly."""


@dataclass(frozen=True)
class GridLimits:
    """Tolerances of :func:`judge_grid`.

    Attributes
    ----------
    pitch_rel : float
        Largest relative difference of estimated and metadata pitch (0.03: an Illum's 14.29 px
        pitch estimated as 13.9–14.7 px still passes; a lattice locked onto texture does not).
    rotation_deg : float
        Largest difference of estimated and metadata rotation, degrees.
    residual_rel : float
        Largest RMS residual of the regular fit, as a fraction of the pitch.
    """

    pitch_rel: float = 0.03
    rotation_deg: float = 1.0
    residual_rel: float = 0.25


def _rotation_gap(estimated: float, stated: float, *, kind: str) -> float:
    """Smallest angle (degrees) between two grid rotations, modulo the lattice symmetry."""
    period = 60.0 if kind == "hex" else 90.0
    d = math.degrees(estimated - stated)
    return abs((d + period / 2) % period - period / 2)


def judge_grid(estimate: Any, hint: Mapping[str, Any] | None, *, what: str, source: str,
               limits: GridLimits = GridLimits()) -> None:
    """Raise :class:`GridEvidenceError` unless the grid estimate is supported by the evidence.

    Parameters
    ----------
    estimate : GridEstimate
        The estimate (``model.pitch_x``, ``model.rotation``, ``model.kind``, ``residual_rms``).
    hint : mapping or None
        The capture's ``lenslet_hint`` (``pitch`` px, ``rotation`` rad, optional), or ``None``.
    what : str, keyword-only
        The capture, named in the message (its file when known).
    source : str, keyword-only
        ``"white"`` or ``"raw"``: which image the grid was estimated from.
    limits : GridLimits, keyword-only

    Raises
    ------
    GridEvidenceError
        Naming the capture, the estimated and the stated figures and the tolerance.
    """
    model = estimate.model
    pitch, rot = float(model.pitch_x), float(model.rotation)
    image = "the white image" if source == "white" else "the scene itself (no white image was given)"
    found = f"the lenslet grid estimated from {image} has pitch {pitch:.2f} px, rotation {math.degrees(rot):.2f}°"
    advice = ("; give the camera's white images (--white FOLDER or caldata-*.tar)" if source != "white"
              else "; check the white image belongs to this camera")
    hint = dict(hint or {})
    stated_pitch = hint.get("pitch")
    if stated_pitch is not None and abs(pitch / float(stated_pitch) - 1.0) > limits.pitch_rel:
        raise GridEvidenceError(
            f"{what}: {found}, but the capture's metadata say pitch {float(stated_pitch):.2f} px "
            f"(devices.mla.lensPitch / devices.sensor.pixelPitch; tolerance {limits.pitch_rel:.0%}){advice}")
    stated_rot = hint.get("rotation")
    if stated_rot is not None and _rotation_gap(rot, float(stated_rot), kind=model.kind) > limits.rotation_deg:
        raise GridEvidenceError(
            f"{what}: {found}, but the capture's metadata say rotation {math.degrees(float(stated_rot)):.2f}° "
            f"(devices.mla.rotation; tolerance {limits.rotation_deg:g}°){advice}")
    rms = float(estimate.residual_rms)
    if not rms <= limits.residual_rel * pitch:
        raise GridEvidenceError(
            f"{what}: {found} and fits its lenslet spots with an RMS residual of {rms:.2f} px "
            f"({rms / pitch:.0%} of the pitch; at most {limits.residual_rel:.0%} is a lenslet grid){advice}")
