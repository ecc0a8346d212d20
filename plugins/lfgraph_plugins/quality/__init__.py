"""Image-quality assessment of the seed paper (§2.3): BIQA metrics, Diff % (eq. 13), PSNR / SSIM."""

from lfgraph import hookimpl
from lfgraph_plugins.quality.stage import Biqa, BiqaDiff, FrIqa


@hookimpl
def lfgraph_register_stages(register):
    register(Biqa)
    register(BiqaDiff)
    register(FrIqa)
