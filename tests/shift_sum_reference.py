"""Test helper shared by the reader, scene and refocus tests: an independent bilinear refocus of a ROI.

Not a test module (pytest collects ``test_*.py`` only); test modules import it by name, as
``tests/conftest.py`` puts this folder on ``sys.path`` (like ``browser.py`` and ``truth.py``).
"""

from __future__ import annotations

import numpy as np

#: Rec. 601 luma weights, for reducing a light field to grey.
LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)


def shift_sum(grey: np.ndarray, u: np.ndarray, v: np.ndarray, alpha: float, roi, *, pad: int = 0) -> np.ndarray:
    """Independent bilinear refocus of a ROI: mean over views of view(u, v) at (y + α·u, x + α·v).

    ``grey`` is ``(u, v, y, x)``, padded by ``pad`` pixels on each side; ``roi`` =
    ``[y0, y1, x0, x1]`` is unpadded.
    """
    y0, y1, x0, x1 = (c + pad for c in roi)
    acc = np.zeros((y1 - y0, x1 - x0))
    for i, du in enumerate(u):
        for j, dv in enumerate(v):
            sy, sx = alpha * du, alpha * dv
            iy, ix = int(np.floor(sy)), int(np.floor(sx))
            fy, fx = sy - iy, sx - ix
            b = grey[i, j, y0 + iy : y1 + iy + 1, x0 + ix : x1 + ix + 1]
            acc += ((1 - fy) * (1 - fx) * b[:-1, :-1] + fy * (1 - fx) * b[1:, :-1]
                    + (1 - fy) * fx * b[:-1, 1:] + fy * fx * b[1:, 1:])
    return acc / (len(u) * len(v))
