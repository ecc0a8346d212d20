"""Aberration correction of the seed paper (§2.2.1, §3.2): radial distortion and vignetting."""

from lfgraph import hookimpl
from lfgraph_plugins.aberration.stage import DistortionCorrection, VignettingCorrection


@hookimpl
def lfgraph_register_stages(register):
    register(DistortionCorrection)
    register(VignettingCorrection)
