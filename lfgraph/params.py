"""Parameter types shared by many stages: α grids and regions of interest."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

#: The seed paper's focal-stack grid, α = −2 : 0.21 : 2 (MATLAB colon semantics: 20 values).
PAPER_ALPHA = {"start": -2.0, "stop": 2.0, "step": 0.21}


class AlphaRange(BaseModel):
    """An α grid ``start : step : stop`` with MATLAB colon semantics (stop included if hit)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    start: float
    stop: float
    step: Annotated[float, Field(gt=0)]

    @model_validator(mode="after")
    def _ordered(self) -> "AlphaRange":
        if self.stop < self.start:
            raise ValueError(f"stop ({self.stop}) is below start ({self.start})")
        return self

    def values(self) -> np.ndarray:
        """Return the grid as float64 values."""
        n = int(np.floor((self.stop - self.start) / self.step + 1e-9)) + 1
        return self.start + self.step * np.arange(n)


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


AlphaSpec = AlphaRange | Annotated[list[float], Field(min_length=1)]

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
