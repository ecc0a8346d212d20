"""Calibration of the seed paper (§3.1, §3.3, §3.4): checkerboard corners, Zhang's camera calibration over a
group of poses, the comparison with LFToolbox, key parameters, depth calibration, pixel size and FOV."""

from lfgraph import hookimpl


@hookimpl
def lfgraph_register_stages(register):
    from lfgraph_plugins.calibration.stage import CameraCalibration, CheckerboardCorners, LFToolboxPoseComparison

    register(CheckerboardCorners)
    register(CameraCalibration)
    register(LFToolboxPoseComparison)
