"""Parameter types shared by many stages: α grids and regions of interest."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

#: Names that moved to the plugin whose convention they are (deprecated aliases, one release).
_MOVED = {"PAPER_ALPHA": "lfgraph_plugins.refocus.grid"}


def __getattr__(name: str):
    from lfgraph.core.deprecation import moved

    return moved(__name__, name, _MOVED)


#: Most α values of one grid or list: each is one refocused image (the paper's grid has 20).
MAX_ALPHAS = 1000
#: Largest |α| accepted, in pixels per view step (real scenes stay within a few).
MAX_ABS_ALPHA = 1e4

#: One α: finite and within ±:data:`MAX_ABS_ALPHA`.
Alpha = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_ABS_ALPHA, le=MAX_ABS_ALPHA)]


def alpha_count(start: float, stop: float, step: float) -> int:
    """How many values ``start : step : stop`` holds (MATLAB colon semantics, stop included if hit)."""
    return int(np.floor((stop - start) / step + 1e-9)) + 1


class AlphaRange(BaseModel):
    """An α grid ``start : step : stop`` with MATLAB colon semantics (stop included if hit).

    Finite, ``start ≤ stop``, ``step > 0`` and at most :data:`MAX_ALPHAS` values.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    start: Alpha
    stop: Alpha
    step: Annotated[float, Field(gt=0, allow_inf_nan=False)]

    @model_validator(mode="after")
    def _ordered(self) -> "AlphaRange":
        if self.stop < self.start:
            raise ValueError(f"stop ({self.stop}) is below start ({self.start})")
        n = alpha_count(self.start, self.stop, self.step)
        if n > MAX_ALPHAS:
            raise ValueError(f"{self.start}:{self.stop}:{self.step} holds {n} α values, at most {MAX_ALPHAS} "
                             "(each is one refocused image): use a larger step")
        return self

    def values(self) -> np.ndarray:
        """Return the grid as float64 values."""
        return self.start + self.step * np.arange(alpha_count(self.start, self.stop, self.step))


def alpha_values(spec: "AlphaRange | list[float]") -> np.ndarray:
    """Return the α values of a range or an explicit list, as float64."""
    if isinstance(spec, AlphaRange):
        return spec.values()
    values = np.asarray(list(spec), dtype=np.float64)
    if values.size == 0:
        raise ValueError("the α list is empty")
    if not np.all(np.isfinite(values)):
        raise ValueError("the α list holds non-finite values")
    return values


AlphaSpec = AlphaRange | Annotated[list[Alpha], Field(min_length=1, max_length=MAX_ALPHAS)]

#: A region of interest ``[y0, y1, x0, x1]`` (half-open pixel ranges).
ROI = Annotated[list[int], Field(min_length=4, max_length=4)]


def check_roi(name: str, roi: list[int], shape: tuple[int, int]) -> tuple[slice, slice]:
    """Validate a ROI against an image of ``shape`` (rows, cols) and return its slices.

    Raises
    ------
    ValueError
        Naming the ROI, its bounds and the image size when it is empty or outside the image.
    """
    y0, y1, x0, x1 = (int(c) for c in roi)
    ny, nx = shape
    if not (0 <= y0 < y1 <= ny and 0 <= x0 < x1 <= nx):
        raise ValueError(
            f"ROI {name!r} = [{y0}, {y1}, {x0}, {x1}] is outside the {ny}×{nx} image "
            f"(need 0 ≤ y0 < y1 ≤ {ny} and 0 ≤ x0 < x1 ≤ {nx})"
        )
    return slice(y0, y1), slice(x0, x1)
