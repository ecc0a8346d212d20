"""The HTML report: tables, plots and thumbnails from arbitrary inputs, openable offline."""

import base64
import re

import numpy as np
import xarray as xr

from lfgraph.stage import StageContext
from lfgraph_plugins.report.stage import HtmlReport, ReportParams


def test_report_gathers_tables_plots_images_and_sizes(tmp_path):
    alphas = np.linspace(-1, 1, 5)
    search = xr.Dataset(
        {"sharpness": (("roi", "alpha"), np.array([[1, 2, 5, 2, 1], [1, 3, 2, 1, 0.5]], float)),
         "alpha_refined": ("roi", [0.02, -0.48]),
         "refocused": (("roi", "y", "x", "channel"), np.random.default_rng(0).random((2, 20, 30, 3)))},
        coords={"roi": ["near", "far"], "alpha": alphas},
        attrs={"lfgraph:stage": "alpha-search", "lfgraph:store_bytes": 3 * 2**20, "lfgraph:seconds": 1.5})
    diff = xr.Dataset({"diff_percent": (("roi", "metric"), [[12.5, -3.0], [7.25, 1.0]])},
                      coords={"roi": ["near", "far"], "metric": ["tenengrad", "intensity"]})
    ctx = StageContext(capture="cap", node="report", artifact_dir=tmp_path / "files")
    out = HtmlReport().run({"search": search, "diff": diff}, ReportParams(title="T"), ctx)
    page = (tmp_path / "files" / "report.html").read_text()
    assert out.attrs["report"].endswith("report.html")
    assert "<td>3.00</td>" in page and "<td>1.5</td>" in page  # size (MiB) and seconds
    assert "<td>12.5</td>" in page and "<td>-3</td>" in page  # the Diff % table
    pngs = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page)
    assert len(pngs) == 3  # one plot + two depth images
    assert all(base64.b64decode(p)[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert "http" not in page.replace("http-equiv", "")  # nothing fetched: offline
