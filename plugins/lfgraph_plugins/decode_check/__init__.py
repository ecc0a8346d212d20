"""Checks of a lenslet decode: the naive per-lenslet baseline, Tenengrad comparison, contact sheets.

Kernels (pure numpy / OpenCV, one algorithm per module):

* :mod:`.naive` — the naive per-lenslet average (one pixel per lenslet: the mean of its
  micro-image in the devignetted sensor image), on the decode's output pixels;
* :mod:`.compare` — exposure-free Tenengrad of the central view, the naive average and the
  mean of all views, over a region and per ROI;
* :mod:`.sheets` — display-only grey-world balance and labelled PNG panels.

Stages (:mod:`.stage`): ``lenslet-naive-compare`` (inputs ``raw`` = the capture, ``lf`` = the
``lenslet-decode`` output) and ``contact-sheet`` (input ``lf``, optional ``compare`` and
``search`` = an ``alpha-search`` output), registered through this package's own ``lfgraph``
entry point (``decode_check``), above the ``decode`` plugin whose kernels it reuses.
"""

import importlib

from lfgraph import hookimpl

__all__ = ["compare_sharpness", "lenslet_means", "naive_lenslet_image", "relative_tenengrad", "sensor_image"]

_HOME = {"compare_sharpness": "compare", "relative_tenengrad": "compare", "lenslet_means": "naive",
         "naive_lenslet_image": "naive", "sensor_image": "naive"}


def __getattr__(name):
    # The kernels (OpenCV) load on first use, not when the decode plugin registers these stages.
    if name in _HOME:
        return getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@hookimpl
def lfgraph_register_stages(register):
    from lfgraph_plugins.decode_check.stage import ContactSheet, LensletNaiveCompare

    register(LensletNaiveCompare)
    register(ContactSheet)
