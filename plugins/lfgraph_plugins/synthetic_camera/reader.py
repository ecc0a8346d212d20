"""Reader ``synthetic-lytro``: a physically-based synthetic Lytro Illum capture, written as real
files (``.LFR`` + white-image folder + ground truth) and read back through the ``lytro-lfr``
reader's kernel.
"""

from __future__ import annotations

import json
from typing import Annotated, Literal

from pydantic import Field

from lfgraph import Params, Reader
from lfgraph.model import ATTR_GRID, ATTR_GROUND_TRUTH, RAW_DIMS, RAW_VAR, WHITE_VAR, json_attr
from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets
from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams

Size = Literal["full"] | Annotated[tuple[int, int], Field(description="[lenslet rows, lenslet cols]")]


class SyntheticLytroParams(Params):
    camera: CameraParams = CameraParams()
    scene: SceneParams = SceneParams()
    size: Annotated[Size, Field(description="'full' (the camera's sensor, 7728×5368 by default) or "
                                            "[rows, cols] of lenslets for a small centred crop")] = "full"
    seed: Annotated[int, Field(ge=0, description="noise seed")] = 0
    ideal_lf: Annotated[bool, Field(description="also write ideal_lf.npy / ideal_weight.npy")] = True
    true_grid: Annotated[bool, Field(description="put the true lenslet grid in attrs 'lenslet_grid' (decoders "
                                                 "then skip grid estimation)")] = False


def resolve_camera(params: SyntheticLytroParams) -> CameraParams:
    """The camera of ``params`` with its sensor sized by ``size``."""
    if params.size == "full":
        return params.camera
    rows, cols = params.size
    return camera_for_lenslets(int(rows), int(cols), params.camera)


class SyntheticLytro(Reader):
    id = "synthetic-lytro"
    version = "1"
    metadata_keys = ()
    description = ("Synthetic Lytro Illum (thin lens, hexagonal MLA, GRBG 10-bit, vignetting, noise) imaging "
                   "textured planes at known distances: writes .LFR + white images + ground truth to the "
                   "artifact folder, returns raw/white as lytro-lfr does plus attrs ground_truth and rois.")
    Params = SyntheticLytroParams
    outputs = {RAW_VAR: RAW_DIMS, WHITE_VAR: RAW_DIMS}

    def run(self, inputs, params, ctx):
        from lfgraph.core import progress
        from lfgraph_plugins.lytro.capture import load_lfr
        from lfgraph_plugins.synthetic_camera.files import write_synthetic_capture  # SciPy loads at run

        camera = resolve_camera(params)
        paths = write_synthetic_capture(ctx.artifact_dir, camera, params.scene, seed=params.seed,
                                        ideal_lf=params.ideal_lf,
                                        progress=lambda done, total: progress.report(done, total, what="band"))
        ds = load_lfr(paths["lfr"], white_images=paths["white_images"])
        truth = json.loads(paths["ground_truth"].read_text(encoding="utf-8"))
        ds.attrs[ATTR_GROUND_TRUTH] = json_attr({k: v for k, v in truth.items() if k != "files"})
        ds.attrs["rois"] = json_attr(truth["rois"])
        ds.attrs["synthetic_files"] = {k: str(p) for k, p in paths.items()}
        if params.true_grid:
            ds.attrs[ATTR_GRID] = truth["optics"]["lenslet_grid"]
        return ds
