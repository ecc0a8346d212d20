"""Calibration of the seed paper (§3.1, §3.3, §3.4): checkerboard corners, Zhang's camera calibration over a
group of poses, the comparison with LFToolbox, key parameters, depth calibration, pixel size and FOV."""

from lfgraph import hookimpl


@hookimpl
def lfgraph_register_stages(register):
    from lfgraph_plugins.calibration.depth_plots_stage import PlotDepthCalibration
    from lfgraph_plugins.calibration.depth_stage import DepthCalibration
    from lfgraph_plugins.calibration.fov_stage import PixelSizeFov
    from lfgraph_plugins.calibration.keyparams_stage import KeyParameters
    from lfgraph_plugins.calibration.stage import CameraCalibration, CheckerboardCorners, LFToolboxPoseComparison
    from lfgraph_plugins.calibration.vs_truth_stage import CalibrationVsTruth

    register(CheckerboardCorners)
    register(CameraCalibration)
    register(LFToolboxPoseComparison)
    register(CalibrationVsTruth)
    register(PixelSizeFov)
    register(DepthCalibration)
    register(PlotDepthCalibration)
    register(KeyParameters)
