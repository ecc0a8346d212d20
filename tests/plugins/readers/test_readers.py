"""Readers ``hci4d`` and ``view-folder``, the image and PFM kernels, and their error messages."""

from __future__ import annotations

import shutil
import warnings

import cv2
import numpy as np
import pytest

from lfgraph.model import view_offsets
from lfgraph.plugins.stage import StageContext
from lfgraph.testing import shared_data
from lfgraph_plugins.quality.metrics import tenengrad
from lfgraph_plugins.readers.hci4d import find_hci_files, load_hci4d
from lfgraph_plugins.readers.images import read_image, read_views
from lfgraph_plugins.readers.pattern import compile_pattern, scan_view_grid
from lfgraph_plugins.readers.pfm import read_pfm, write_pfm
from lfgraph_plugins.readers.stage import Hci4dReader, ViewFolderReader

from shift_sum_reference import LUMA, shift_sum

CTX = StageContext(capture="test", node="source")


def rgb_file(path, image_rgb: np.ndarray):
    """Write an RGB (or grey) integer image with OpenCV (which expects BGR)."""
    data = image_rgb[..., ::-1] if image_rgb.ndim == 3 else image_rgb
    assert cv2.imwrite(str(path), np.ascontiguousarray(data))
    return path


def make_grid(folder, n_rows=3, n_cols=4, *, name="view_{r}_{c}.png", size=(6, 5), base=1):
    """Small PNG views whose pixel (0, 0) encodes (row, col): R = 10·row, G = 10·col."""
    folder.mkdir(parents=True, exist_ok=True)
    for r in range(base, base + n_rows):
        for c in range(base, base + n_cols):
            img = np.full(size + (3,), 100, np.uint8)
            img[0, 0, 0], img[0, 0, 1] = 10 * r, 10 * c
            rgb_file(folder / name.format(r=r, c=c), img)
    return folder


def read_folder(**params):
    reader = ViewFolderReader()
    return reader.run({}, reader.Params(**params), CTX)


# ---------------------------------------------------------------- registration


def test_readers_are_registered():
    from lfgraph.plugins.loading import load_plugins

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # other areas' entry points may not exist yet
        registry = load_plugins().registry
    assert registry.reader("hci4d") is Hci4dReader
    assert registry.reader("view-folder") is ViewFolderReader


# ---------------------------------------------------------------- HCI 4D


@pytest.fixture(scope="module")
def antinous():
    folder = shared_data("hci4d_antinous")
    reader = Hci4dReader()
    return folder, reader.run({}, reader.Params(path=str(folder)), CTX)


def test_hci_antinous_loads_views_and_ground_truth(antinous):
    folder, ds = antinous
    assert ds["lf"].shape == (9, 9, 512, 512, 3) and ds["lf"].dtype == np.float32
    assert list(ds["channel"].values) == ["R", "G", "B"]
    np.testing.assert_array_equal(ds["u"].values, view_offsets(9))
    lf = ds["lf"].values
    assert 0.0 <= lf.min() and lf.max() <= 1.0
    # row-major: u = idx // 9 (row), v = idx % 9 (column), RGB order, /255
    for idx, (u, v) in {40: (0, 0), 8: (-4, 4), 72: (4, -4), 12: (-3, -1)}.items():
        raw = cv2.imread(str(folder / f"input_Cam{idx:03d}.png"))[..., ::-1] / 255.0
        np.testing.assert_allclose(ds["lf"].sel(u=u, v=v).values, raw, atol=1e-6)
    d = ds["gt_disparity"].values
    assert d.shape == (512, 512) and d.dtype == np.float32
    assert -3.2 < d.min() < -3.0 and 2.6 < d.max() < 2.8
    np.testing.assert_array_equal(ds["gt_alpha"].values, -d)
    gt = ds.attrs["ground_truth"]
    assert gt["alpha"] == "gt_alpha" and gt["alpha_per_disparity"] == -1.0
    assert gt["alpha_range"] == [-2.8, 3.3]
    assert ds.attrs["hci_parameters"]["extrinsics"]["num_cams_x"] == 9
    assert ds.attrs["hci_parameters"]["meta"]["scene"] == "antinous"


def test_hci_alpha_is_minus_disparity(antinous):
    """The sharp α is −HCI disparity; two crops of different disparity also check the PFM flip."""
    _, ds = antinous
    grey = ds["lf"].values @ LUMA
    u, v = ds["u"].values, ds["v"].values
    d = ds["gt_disparity"].values
    for roi in ([64, 128, 192, 256], [320, 384, 192, 256]):  # d ≈ +2.3 and +1.2
        disp = float(np.median(d[roi[0]:roi[1], roi[2]:roi[3]]))
        sharp_minus = tenengrad(shift_sum(grey, u, v, -disp, roi))
        sharp_plus = tenengrad(shift_sum(grey, u, v, +disp, roi))
        assert sharp_minus > 3 * sharp_plus
        alphas = np.arange(-3.0, 3.001, 0.1)
        best = alphas[np.argmax([tenengrad(shift_sum(grey, u, v, a, roi)) for a in alphas])]
        assert abs(best - (-disp)) <= 0.15, (roi, best, disp)


def test_hci_source_files(antinous):
    folder, _ = antinous
    reader = Hci4dReader()
    files = reader.source_files(reader.Params(path=str(folder)), CTX)
    names = {f.name for f in files}
    assert len(files) == 83 and {"input_Cam000.png", "input_Cam080.png", "gt_disp_lowres.pfm",
                                  "parameters.cfg"} <= names


def test_hci_small_folder_without_cfg(tmp_path):
    """A 3×3 folder: grid inferred, PFM rows flipped, a missing view named."""
    for idx in range(9):
        rgb_file(tmp_path / f"input_Cam{idx:03d}.png", np.full((4, 5, 3), 20 * idx, np.uint8))
    disp = np.arange(20, dtype=np.float32).reshape(4, 5)
    write_pfm(tmp_path / "gt_disp_lowres.pfm", disp)
    ds = load_hci4d(tmp_path)
    assert ds["lf"].shape == (3, 3, 4, 5, 3)
    np.testing.assert_allclose(ds["lf"].sel(u=-1, v=1).values, 40 / 255)  # Cam002: row 0, col 2
    np.testing.assert_array_equal(ds["gt_alpha"].values, -disp)
    (tmp_path / "input_Cam004.png").unlink()
    with pytest.raises(ValueError, match=r"1 view\(s\) missing.*input_Cam004\.png"):
        find_hci_files(tmp_path)


def test_hci_missing_folder(tmp_path):
    reader = Hci4dReader()
    with pytest.raises(FileNotFoundError, match="nope: HCI scene folder not found"):
        reader.run({}, reader.Params(path=str(tmp_path / "nope")), CTX)


# ---------------------------------------------------------------- PFM


def test_pfm_reads_bottom_up_rows_in_both_byte_orders(tmp_path):
    values = np.array([1, 2, 3, 4, 5, 6], dtype=np.float32)  # file order: bottom row first
    (tmp_path / "le.pfm").write_bytes(b"Pf\n3 2\n-1.0\n" + values.astype("<f4").tobytes())
    (tmp_path / "be.pfm").write_bytes(b"Pf\n3 2\n1.0\n" + values.astype(">f4").tobytes())
    top_down = np.array([[4, 5, 6], [1, 2, 3]], dtype=np.float32)
    np.testing.assert_array_equal(read_pfm(tmp_path / "le.pfm"), top_down)
    np.testing.assert_array_equal(read_pfm(tmp_path / "be.pfm"), top_down)
    colour = np.random.default_rng(0).random((3, 4, 3)).astype(np.float32)
    np.testing.assert_array_equal(read_pfm(write_pfm(tmp_path / "c.pfm", colour, little_endian=False)), colour)


def test_pfm_errors(tmp_path):
    (tmp_path / "short.pfm").write_bytes(b"Pf\n3 2\n-1.0\n" + b"\0" * 20)
    with pytest.raises(ValueError, match=r"short\.pfm: PFM data truncated"):
        read_pfm(tmp_path / "short.pfm")
    (tmp_path / "bad.pfm").write_bytes(b"P6\n3 2\n255\n" + b"\0" * 18)
    with pytest.raises(ValueError, match=r"bad\.pfm: not a PFM file"):
        read_pfm(tmp_path / "bad.pfm")


# ---------------------------------------------------------------- real view folders


def test_epinet_illum_folder_is_9x9():
    folder = shared_data("lytro_illum_decoded_epinet_2067")
    ds = read_folder(path=str(folder), pattern="2067_{row:02d}_{col:02d}.png", views=[9, 9])
    assert ds["lf"].shape == (9, 9, 383, 552, 3)
    raw = cv2.imread(str(folder / "2067_01_09.png"))[..., ::-1] / 255.0  # row 1 = top, col 9 = right
    np.testing.assert_allclose(ds["lf"].sel(u=-4, v=4).values, raw, atol=1e-6)


def test_jaramillo_f01_folder_is_10x10_with_half_integer_offsets():
    folder = shared_data("lytro_F01_decoded_jaramillo_IMG_0001")
    reader = ViewFolderReader()
    params = reader.Params(path=str(folder), pattern="IMG_0001_{frame:03d}_{row:02d}_{col:02d}.png")
    ds = reader.run({}, params, CTX)
    assert ds["lf"].shape == (10, 10, 256, 256, 3)
    np.testing.assert_array_equal(ds["u"].values, np.arange(-4.5, 4.51, 1.0))
    np.testing.assert_array_equal(ds["v"].values, np.arange(-4.5, 4.51, 1.0))
    # the frame counter is serpentine: row 2, col 1 is frame 020 — the name's row/col decide
    raw = cv2.imread(str(folder / "IMG_0001_020_02_01.png"))[..., ::-1] / 255.0
    np.testing.assert_allclose(ds["lf"].sel(u=-3.5, v=-4.5).values, raw, atol=1e-6)
    files = reader.source_files(params, CTX)
    assert len(files) == 100 and "IMG_0001__Decoded_Thumb.png" not in {f.name for f in files}


def test_hci2013_buddha_first_index_is_vertical():
    """SOURCES.md: buddha's R_C.png has the vertical index first; check it on the parallax."""
    folder = shared_data("hci2013_buddha")
    grid = scan_view_grid(folder, "{row}_{col}.png")
    assert grid.shape == (9, 9) and grid.paths[0, 4].name == "1_5.png"
    crop = np.s_[64:192, 640:768]

    def grey(u, v):
        return (read_image(grid.paths[u, v]) @ LUMA)[crop].astype(np.float64)

    (ux, uy), _ = cv2.phaseCorrelate(grey(0, 4), grey(8, 4))  # along u (first index)
    (vx, vy), _ = cv2.phaseCorrelate(grey(4, 0), grey(4, 8))  # along v (second index)
    assert abs(uy) > 3 and abs(ux) < 0.5  # moving along u shifts rows
    assert abs(vx) > 3 and abs(vy) < 0.5  # moving along v shifts columns
    assert np.sign(uy) == np.sign(vx)  # one disparity sign on both axes


# ---------------------------------------------------------------- view-folder on small files


def test_view_folder_grid_order_transpose_and_index_base(tmp_path):
    make_grid(tmp_path / "a", 3, 4)
    ds = read_folder(path=str(tmp_path / "a"), pattern="view_{row}_{col}.png", views=[3, 4])
    px = np.round(ds["lf"].values[:, :, 0, 0, :2] * 255)
    assert ds["lf"].shape == (3, 4, 6, 5, 3)
    rows, cols = np.meshgrid(np.arange(1, 4), np.arange(1, 5), indexing="ij")
    np.testing.assert_array_equal(px[..., 0], 10 * rows)  # u = the name's row
    np.testing.assert_array_equal(px[..., 1], 10 * cols)  # v = the name's col
    t = read_folder(path=str(tmp_path / "a"), pattern="view_{row}_{col}.png", transpose=True, views=[4, 3])
    np.testing.assert_array_equal(t["lf"].values, np.swapaxes(ds["lf"].values, 0, 1))
    make_grid(tmp_path / "b", 2, 2, base=0, name="{r:02d}{c:02d}.png")
    z = read_folder(path=str(tmp_path / "b"), pattern="{row:02d}{col:02d}.png", index_base=0)
    assert z["lf"].shape[:2] == (2, 2)


def test_image_kernel_bit_depths_and_channels(tmp_path):
    rng = np.random.default_rng(1)
    img16 = rng.integers(0, 65536, (5, 7, 3), dtype=np.uint16)
    for ext in ("png", "tif"):
        np.testing.assert_allclose(read_image(rgb_file(tmp_path / f"a.{ext}", img16)), img16 / 65535, atol=1e-6)
    grey8 = rng.integers(0, 256, (5, 7), dtype=np.uint8)
    out = read_image(rgb_file(tmp_path / "g.png", grey8))
    assert out.shape == (5, 7, 1) and np.allclose(out[..., 0], grey8 / 255)
    red = np.zeros((8, 8, 3), np.uint8)
    red[..., 0] = 255
    jpg = read_image(rgb_file(tmp_path / "r.jpg", red))
    assert jpg[..., 0].min() > 0.9 and jpg[..., 2].max() < 0.1  # BGR → RGB
    views = read_views([tmp_path / "a.png", tmp_path / "a.tif"] * 3, threads=2)
    assert views.shape == (6, 5, 7, 3) and views.dtype == np.float32


# ---------------------------------------------------------------- bad input


def test_missing_view_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="absent: view folder not found"):
        read_folder(path=str(tmp_path / "absent"), pattern="{row}_{col}.png")


def test_missing_view_is_named(tmp_path):
    make_grid(tmp_path, 3, 4)
    (tmp_path / "view_2_3.png").unlink()
    with pytest.raises(ValueError, match=r"1 view\(s\) missing from the 3×4 grid \(found 11 of 12\): view_2_3\.png"):
        read_folder(path=str(tmp_path), pattern="view_{row}_{col}.png")


def test_missing_view_in_copy_of_real_set(tmp_path):
    folder = shared_data("lytro_F01_decoded_jaramillo_IMG_0001")
    for name in ("IMG_0001_001_01_01.png", "IMG_0001_002_01_02.png", "IMG_0001_019_02_02.png"):
        shutil.copy(folder / name, tmp_path / name)
    with pytest.raises(ValueError, match=r"missing .*\(found 3 of 4\): IMG_0001_\*_02_01\.png"):
        read_folder(path=str(tmp_path), pattern="IMG_0001_{frame:03d}_{row:02d}_{col:02d}.png")


def test_corrupt_image_is_named(tmp_path):
    make_grid(tmp_path, 2, 2)
    data = (tmp_path / "view_2_1.png").read_bytes()
    (tmp_path / "view_2_1.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"view_2_1\.png: cannot decode image \(truncated or corrupt\)"):
        read_folder(path=str(tmp_path), pattern="view_{row}_{col}.png")
    (tmp_path / "view_2_1.png").write_bytes(b"")
    with pytest.raises(ValueError, match=r"view_2_1\.png: cannot decode image \(the file is empty\)"):
        read_image(tmp_path / "view_2_1.png")
    with pytest.raises(FileNotFoundError, match=r"view_9_9\.png: image file not found"):
        read_image(tmp_path / "view_9_9.png")


def test_wrong_number_of_views(tmp_path):
    make_grid(tmp_path, 3, 4)
    with pytest.raises(ValueError, match=r"wrong number of views: .* matches 12 files .* views = \[3, 3\] expects 9"):
        read_folder(path=str(tmp_path), pattern="view_{row}_{col}.png", views=[3, 3])
    with pytest.raises(ValueError, match=r"missing from the 4×4 grid \(found 12 of 16\): view_4_1\.png"):
        read_folder(path=str(tmp_path), pattern="view_{row}_{col}.png", views=[4, 4])


def test_pattern_matching_nothing(tmp_path):
    make_grid(tmp_path, 2, 2)
    with pytest.raises(ValueError, match=r"no file matches the view pattern '2067_\{row:02d\}_\{col:02d\}\.png' "
                                         r"\(the folder has e\.g\. view_1_1\.png"):
        read_folder(path=str(tmp_path), pattern="2067_{row:02d}_{col:02d}.png")


def test_views_of_different_shapes(tmp_path):
    make_grid(tmp_path, 2, 2)
    rgb_file(tmp_path / "view_1_2.png", np.zeros((7, 5, 3), np.uint8))
    with pytest.raises(ValueError, match=r"view_1_2\.png: image is 7×5 with 3 channels but view_1_1\.png is 6×5"):
        read_folder(path=str(tmp_path), pattern="view_{row}_{col}.png")


def test_bad_patterns_and_duplicates(tmp_path):
    with pytest.raises(ValueError, match=r"has no \{col\} field"):
        compile_pattern("view_{row}.png")
    with pytest.raises(ValueError, match="touch"):
        compile_pattern("{row}{col}.png")
    make_grid(tmp_path, 1, 2, name="x_1_{r}_{c}.png")
    make_grid(tmp_path, 1, 2, name="x_2_{r}_{c}.png")
    with pytest.raises(ValueError, match=r"x_1_1_1\.png and x_2_1_1\.png both give view row 1, col 1"):
        scan_view_grid(tmp_path, "x_{frame}_{row}_{col}.png")
    make_grid(tmp_path / "z", 1, 1, base=0)
    with pytest.raises(ValueError, match=r"view_0_0\.png has row 0, col 0, below index_base 1"):
        scan_view_grid(tmp_path / "z", "view_{row}_{col}.png")


def test_srgb_transfer_is_undone_exactly():
    from lfgraph_plugins.readers.images import srgb_to_linear

    linear = np.linspace(0, 1, 101, dtype=np.float64)
    encoded = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)
    np.testing.assert_allclose(srgb_to_linear(encoded), linear, atol=2e-6)
