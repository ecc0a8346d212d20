"""The HTML report: a capture card (named ROIs, crops at α, plot, quality table with units,
timings), the paper's figures beside ours, and the page in a real headless Chromium."""

import base64
import re

import numpy as np
import pytest
import xarray as xr

from lfgraph.model import make_light_field
from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.report.stage import HtmlReport, ReportParams

from browser import is_blank, open_offline

NY, NX = 40, 64
ROIS = {"near": [4, 20, 6, 30], "far": [22, 38, 36, 60]}  # y0, y1, x0, x1
ALPHA = {"near": -0.5, "far": 0.75}


def _inputs():
    """A 3×3 light field whose centre view is black but for a white square; its search, BIQA, Diff %, FR-IQA."""
    rng = np.random.default_rng(0)
    lf = np.full((3, 3, NY, NX, 3), 0.2, np.float32)
    lf[1, 1, 10:14, 10:14] = 1.0
    light = make_light_field(lf, attrs={"lfgraph:stage": "select-views", "lfgraph:seconds": 0.25,
                                        "lfgraph:store_bytes": 2**20})
    names = list(ROIS)
    alphas = np.linspace(-1, 1, 9)
    sharp = np.array([np.exp(-((alphas - ALPHA[n]) ** 2) / 0.1) for n in names])
    search = xr.Dataset(
        {"sharpness": (("roi", "alpha"), sharp),
         "alpha_refined": ("roi", [ALPHA[n] for n in names]),
         "alpha_truth": ("roi", [ALPHA[n] + 0.01 for n in names]),
         "roi_bounds": (("roi", "bound"), np.array([ROIS[n] for n in names])),
         "refocused": (("roi", "y", "x", "channel"), rng.random((2, NY, NX, 3), dtype=np.float32))},
        coords={"roi": names, "alpha": alphas, "bound": ["y0", "y1", "x0", "x1"]},
        attrs={"lfgraph:stage": "alpha-search", "lfgraph:seconds": 1.5, "lfgraph:store_bytes": 3 * 2**20})
    biqa = xr.Dataset({"metrics": (("roi", "metric"), [[0.25, 0.5, 0.01, 0.3], [0.125, 0.4, 0.02, 0.6]])},
                      coords={"roi": names, "metric": ["tenengrad", "gradient", "lov", "intensity"]})
    diff = xr.Dataset({"diff_percent": (("roi", "metric"), [[12.5, -3.0, 1.0, 2.0], [7.25, 1.0, 0.5, -1.0]])},
                      coords={"roi": ["near", "far"], "metric": ["tenengrad", "gradient", "lov", "intensity"]})
    fr = xr.Dataset({"psnr": ("roi", [41.5, 39.0]), "ssim": ("roi", [0.991, 0.982])}, coords={"roi": ["lion", "far"]})
    return {"lf": light, "search": search, "biqa": biqa, "diff": diff, "fr": fr}


def _report(tmp_path, inputs=None, **params):
    ctx = StageContext(capture="cap-1", node="report", artifact_dir=tmp_path / "files")
    out = HtmlReport().run(inputs or _inputs(), ReportParams(title="T", **params), ctx)
    return out, (tmp_path / "files" / "report.html")


def test_card_names_rois_marks_alpha_and_states_units(tmp_path):
    out, path = _report(tmp_path)
    page = path.read_text()
    assert out.attrs["report"] == str(path)
    # ROIs drawn at their bounds on the central view and named
    for name, (y0, y1, x0, x1) in ROIS.items():
        assert f"<rect x='{x0}' y='{y0}' width='{x1 - x0}' height='{y1 - y0}'" in page
        assert re.search(rf"<text [^>]*>{name}</text>", page)
    assert f"viewBox='0 0 {NX} {NY}'" in page
    # each ROI's crop at its α, with the ground truth
    assert "<b>near</b> refocused at α = -0.500 (truth -0.490)" in page
    assert "<b>far</b> refocused at α = +0.750 (truth +0.760)" in page
    # the quality table: units, direction marks and the values given
    for head in ("α [px/view]", "|α − truth| [px/view] ↓", "T (biqa) [intensity²] ↑", "In (biqa) [intensity] ↑",
                 "Diff % T (diff) [%] ↑", "PSNR (fr) [dB] ↑", "SSIM (fr) ↑"):
        assert f">{head}</th>" in page, head
    assert "<td>12.5</td>" in page and "<td>-3</td>" in page and "<td>0.125</td>" in page
    assert "<td>39</td>" in page  # fr's 'far'; its 'lion' is not a ROI of this search
    assert "higher is better" in page and "lower is better" in page
    # timings: each input's compute seconds and MiB
    assert "<td>select-views</td><td>0.25</td><td>1</td>" in page
    assert "<td>alpha-search</td><td>1.5</td><td>3</td>" in page
    pngs = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page)
    assert len(pngs) == 4  # central view + plot + two crops
    assert all(base64.b64decode(p)[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert not re.search(r"(src|href)=['\"]?(https?:)?//", page)  # nothing to fetch


def test_central_view_is_the_centre_view_with_its_white_square(tmp_path):
    import cv2

    _, path = _report(tmp_path)
    first = re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", path.read_text())[1]
    img = cv2.imdecode(np.frombuffer(base64.b64decode(first), np.uint8), cv2.IMREAD_GRAYSCALE)
    assert img.shape == (NY, NX)
    assert img[10:14, 10:14].min() == 255 and img[20:, 20:].max() < 255  # only view (0, 0) has the square


def test_paper_figures_beside_ours(tmp_path):
    inputs = _inputs()
    inputs["corrected"] = xr.Dataset({"R_percent": ("point", np.linspace(0.5, 1.3, 9))})
    inputs["diff"] = inputs["diff"].assign_coords(roi=["lion", "rhino"])
    _, path = _report(tmp_path, inputs, paper={"corrected": "table3", "diff": "table7:original-corrected",
                                               "fr": "table8:planar", "lf": "table10:original"})
    page = path.read_text()
    assert "Table 3 analogue" in page and "<td>1</td><td>0.5</td><td>0.71</td>" in page
    # lion: ours T = 12.5 beside the paper's 0.16 (Table 7, original vs corrected)
    assert "<td>lion</td><td>12.5</td><td>0.16</td><td>-3</td><td>0.84</td>" in page
    assert "<td>lion</td><td>41.5</td><td>44.22</td><td>0.991</td><td>0.997</td>" in page  # Table 8, planar
    assert "<td>far</td><td>39</td><td>—</td>" in page  # no such object in the paper
    assert "<td>original</td><td>1.049</td><td>397.2</td><td>0.25</td><td>217</td>" in page  # Table 10


def test_bad_paper_mapping_names_the_input(tmp_path):
    with pytest.raises(ValueError, match=r"params.paper names input 'nope', which is not an input"):
        _report(tmp_path, paper={"nope": "table3"})
    with pytest.raises(ValueError, match=r"maps input 'biqa' to table8:planar, but it has none of that table's"):
        _report(tmp_path, paper={"biqa": "table8:planar"})
    with pytest.raises(Exception, match="table9"):
        ReportParams(paper={"biqa": "table9"})


def test_without_a_search_the_card_says_so_and_inputs_are_shown_generically(tmp_path):
    inputs = _inputs()
    del inputs["search"]
    _, path = _report(tmp_path, inputs)
    page = path.read_text()
    assert "No α search among the inputs" in page
    assert "Other inputs" in page and "biqa" in page


def test_report_in_headless_chromium(chromium, tmp_path):
    _, path = _report(tmp_path)
    page = open_offline(chromium, path, width=1100, height=900)
    assert page.problems() == []  # no console error, no remote request, every image decoded
    assert page.image_count() == 4
    shot = page.screenshot()
    assert not is_blank(shot)
    # the ROI outlines land on the image where the ROIs are: SVG overlay and image share a box
    boxes = page.page.evaluate("""() => {
        const img = document.querySelector('.over img').getBoundingClientRect();
        return Array.from(document.querySelectorAll('.over rect')).map(r => {
            const b = r.getBoundingClientRect();
            return [(b.left - img.left) / img.width, (b.top - img.top) / img.height,
                    (b.right - img.left) / img.width, (b.bottom - img.top) / img.height];
        });
    }""")
    for (name, (y0, y1, x0, x1)), box in zip(ROIS.items(), boxes):
        assert box == pytest.approx([x0 / NX, y0 / NY, x1 / NX, y1 / NY], abs=0.02), name
