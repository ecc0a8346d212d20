"""The shipped pipelines, run end to end through the CLI into temporary workdirs."""

import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.testing import shared_data
from truth import measured_disparity, read_pfm_rows_top_down

ROOT_CATALOG = Path(__file__).resolve().parents[1] / "data-catalog.yaml"
# The demo scene as the catalog's synthetic-illum entry states it (camera defaults): lion, rhino
# and bear at 0.20, 0.25 and 0.30 m; the camera focuses at 0.25 m. By the README's α convention
# an object at the focus distance is sharp at α = 0 and a nearer one at α < 0.
DEMO_DISTANCES = {"lion": 0.20, "rhino": 0.25, "bear": 0.30}
FOCUS_DISTANCE = 0.25

ROOT = Path(__file__).resolve().parents[1]
PIPELINES = ROOT / "pipelines"


def run(pipeline, workdir, capsys, *extra):
    code = main(["run", str(pipeline), "--workdir", str(workdir), "--no-progress", *extra])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("pipeline", sorted(PIPELINES.glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_pipeline_validates(pipeline, capsys):
    assert main(["validate", str(pipeline)]) == 0, capsys.readouterr().err


def test_demo_finds_each_objects_alpha_and_caches(tmp_path, capsys):
    code, out, err = run(PIPELINES / "demo.yaml", tmp_path, capsys)
    assert code == 0, out + err
    search = xr.open_zarr(tmp_path / "synthetic-illum" / "search.zarr")
    assert list(search["roi"].values) == ["lion", "rhino", "bear"]
    _check_against_the_scene(search, xr.open_zarr(tmp_path / "synthetic-illum" / "views.zarr"))
    for name in ("lion", "rhino", "bear"):
        assert f"synthetic-illum/search: {name}: alpha" in out and "ground truth" in out
    assert (tmp_path / "synthetic-illum" / "png.files" / "refocused_lion.png").stat().st_size > 1000
    page = (tmp_path / "synthetic-illum" / "report.files" / "report.html").read_text()
    assert all(f"<b>{name}</b> refocused at α =" in page for name in ("lion", "rhino", "bear"))
    assert (tmp_path / "synthetic-illum" / "plot.files" / "sharpness.png").exists()
    # the capture really went through an LFR container and a white image
    assert (tmp_path / "synthetic-illum" / "source.files" / "capture.LFR").read_bytes()[:4] == b"\x89LFP"
    code, out, _ = run(PIPELINES / "demo.yaml", tmp_path, capsys)
    assert code == 0 and "0 computed, 10 reused, 0 failed" in out


def _check_against_the_scene(search, lf_ds, *, tol=0.1):
    """α per object vs truth from outside the code: the scene's stated distances (order, and
    α = 0 at the focus distance) and the parallax measured in the views by phase correlation."""
    found = {str(r): float(search["alpha_refined"].sel(roi=r)) for r in search["roi"].values}
    assert abs(found["rhino"]) <= tol, found  # at the focus distance
    by_distance = sorted(DEMO_DISTANCES, key=DEMO_DISTANCES.get)
    assert [found[n] for n in by_distance] == sorted(found[n] for n in by_distance), found  # nearer: lower α
    assert found["lion"] < -tol and found["bear"] > tol, found
    lf = np.asarray(lf_ds["lf"].values)
    u, v = lf_ds["u"].values, lf_ds["v"].values
    for name in DEMO_DISTANCES:
        measured = measured_disparity(lf, u, v, search["roi_bounds"].sel(roi=name).values, margin=4)
        print(f"{name}: α found {found[name]:+.3f}, parallax measured {measured:+.3f} px per view")
        assert abs(found[name] - measured) <= tol, (name, found[name], measured)


def _hci_truth(folder, names) -> np.ndarray:
    """−(mean HCI disparity) over each catalog ROI, read from the ground-truth file itself."""
    import yaml

    rois = yaml.safe_load(ROOT_CATALOG.read_text())["captures"]["hci-antinous"]["metadata"]["rois"]
    gt = read_pfm_rows_top_down(folder / "gt_disp_lowres.pfm")
    return np.array([-gt[y0:y1, x0:x1].mean() for y0, y1, x0, x1 in (rois[str(n)] for n in names)])


def test_hci_antinous_alpha_within_0p1_of_ground_truth(tmp_path, capsys):
    folder = shared_data("hci4d_antinous")
    code, out, err = run(PIPELINES / "hci-antinous.yaml", tmp_path, capsys)
    assert code == 0, out + err
    search = xr.open_zarr(tmp_path / "hci-antinous" / "search.zarr")
    assert search.sizes["roi"] >= 8
    errors = np.abs(search["alpha_refined"].values - _hci_truth(folder, search["roi"].values))
    assert "hci-antinous/orientation: capture 'hci-antinous': stepping u moves" in out and ": ok (" in out
    print("antinous |alpha_refined - (-d_gt)| per ROI:", np.round(errors, 3))
    assert np.all(errors <= 0.1), errors
    report = tmp_path / "hci-antinous" / "report.files" / "report.html"
    assert "Timings and store sizes" in report.read_text()


SMALL_SCENES = """\
captures:
""" + "".join(f"""  scene-{i}:
    driver: synthetic-scene
    args: {{seed: {i}, views: 9, size: [72, 108],
            objects: [{{name: near, alpha: 1.1, rect: [12, 60, 8, 48]}},
                      {{name: far, alpha: -0.7, rect: [12, 60, 60, 100]}}]}}
""" for i in range(4))

SCENE_PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  stack: {plugin: focal-stack, inputs: {lf: source}, params: {alpha: [-1, -0.5, 0, 0.5, 1]}}
  search: {plugin: alpha-search, inputs: {lf: source}}
  biqa: {plugin: biqa, inputs: {images: search}}
"""


def test_scene_batch_on_a_local_cluster_matches_threads(tmp_path):
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.execute import run_plan
    from lfgraph.run.outcomes import COMPUTED
    from lfgraph.plugins.loading import load_plugins

    (tmp_path / "catalog.yaml").write_text(SMALL_SCENES)
    (tmp_path / "pipeline.yaml").write_text(SCENE_PIPELINE)
    registry = load_plugins().registry
    cluster_plan = compile_pipeline(tmp_path / "pipeline.yaml", registry, workdir=tmp_path / "cluster")
    results = run_plan(cluster_plan, scheduler="distributed", workers=2, progress=False)
    assert {r.status for r in results} == {COMPUTED}  # which worker ran what is the scheduler's choice
    thread_plan = compile_pipeline(tmp_path / "pipeline.yaml", registry, workdir=tmp_path / "threads")
    run_plan(thread_plan, progress=False)
    for cap in cluster_plan.captures:
        for node in ("source", "stack", "search", "biqa"):
            a = xr.open_zarr(tmp_path / "cluster" / cap / f"{node}.zarr")
            b = xr.open_zarr(tmp_path / "threads" / cap / f"{node}.zarr")
            for var in a.data_vars:
                np.testing.assert_array_equal(a[var].values, b[var].values, err_msg=f"{cap}/{node}/{var}")
        search = xr.open_zarr(tmp_path / "threads" / cap / "search.zarr")
        stated = {"near": 1.1, "far": -0.7}  # the objects' α as SMALL_SCENES gives them
        errors = [abs(float(search["alpha_refined"].sel(roi=n)) - a) for n, a in stated.items()]
        assert np.all(np.array(errors) <= 0.05), (cap, errors)


def test_paper_tables_regenerate_on_synthetic_and_real_illum(tmp_path, capsys):
    shared_data("lytro_illum_decoded_epinet_2067")
    code, out, err = run(PIPELINES / "paper-tables.yaml", tmp_path, capsys)
    assert code == 0, out + err
    for cap in ("synthetic-illum", "epinet-illum-2067"):
        base = tmp_path / cap
        r = xr.open_zarr(base / "corrected.zarr")["R_percent"].values  # Table 3
        assert r.shape == (9,) and r[4] == 0 and r[0] > r[1] > 0
        for node in ("fr_shiftsum", "fr_planar", "fr_hyperfan"):  # Table 8
            fr = xr.open_zarr(base / f"{node}.zarr")
            assert np.all(fr["psnr"].values > 25) and np.all((fr["ssim"].values > 0.5) & (fr["ssim"].values <= 1))
        page = (base / "report.files" / "report.html").read_text()
        assert "Timings and store sizes" in page and "Diff % T (diff_corrected)" in page and "PSNR (fr_planar)" in page
        for table in ("Table 3 analogue", "Table 4/7 analogue", "Table 8 analogue", "Table 10 analogue"):
            assert table in page, table
        # the paper's own figures beside ours: Table 3 at each measurement point (point 1: 0.71 %);
        # Table 8 per object, matched by name (planar, lion: 44.22 dB / 0.997), "—" for an object
        # the paper does not have (EPINET's ROIs)
        assert "<tr><td>1</td>" in page and "<td>0.71</td></tr>" in page
        planar = page[page.index("Table 8 analogue — FR-IQA of the planar"):]
        planar = planar[:planar.index("</table>")]
        if cap == "synthetic-illum":
            assert re.search(r"<tr><td>lion</td><td>[\d.]+</td><td>44.22</td><td>[\d.]+</td><td>0.997</td></tr>", planar), planar
        else:
            assert re.search(r"<tr><td>head</td><td>[\d.]+</td><td>—</td><td>[\d.]+</td><td>—</td></tr>", planar), planar
            assert "44.22" not in planar
    # the vignetting figures on the real Illum views (Table 4 analogue)
    epi = tmp_path / "epinet-illum-2067"
    vig = xr.open_zarr(epi / "corrected_vignetting.zarr")
    before, after = vig["mean_ratio_before"].values, vig["mean_ratio_after"].values
    corners = (np.array([0, 0, -1, -1]), np.array([0, -1, 0, -1]))
    print("EPINET corner views / centre, before:", before[corners].round(3), "after:", after[corners].round(3))
    assert before[corners].min() < 0.97  # the real set's corners are dim (after ≈ 1 is set by the gain)
    diff = xr.open_zarr(epi / "diff_vignetting.zarr")["diff_percent"]
    print("EPINET Diff % corrected vs uncorrected:\n", diff.to_pandas().round(2))
    assert np.all(diff.sel(metric=["tenengrad", "lov", "gradient"]).values > 0)
    # the synthetic capture's α per object survives every branch
    _check_against_the_scene(xr.open_zarr(tmp_path / "synthetic-illum" / "search_corrected.zarr"),
                             xr.open_zarr(tmp_path / "synthetic-illum" / "corrected.zarr"))
