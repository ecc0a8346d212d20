"""Stage ``key-parameters`` (paper eqs. 18–22, Table 2): L_M, D_M, f_m from f_M, z, D_m, L_m and F_MLA."""

from __future__ import annotations

from typing import Annotated

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import json_attr

POSES_KIND = "checkerboard-poses"


class KeyParams(Params):
    f_M_mm: Annotated[float, Field(gt=0, description="main-lens focal length (Table 2: 18.80)")] = 18.80
    D_m_mm: Annotated[float, Field(gt=0, description="microlens diameter (Table 2: 0.20; the Illum's pitch is 0.020)")] = 0.20
    L_m_mm: Annotated[float, Field(gt=0, description="MLA–sensor distance (Table 2: 0.047)")] = 0.047
    F_MLA: Annotated[float, Field(gt=0, description="microlens f-number (the Illum: 2)")] = 2.0
    pose: Annotated[str | None, Field(description="the calibration pose whose board distance is z (Table 1's Tr z); "
                                                  "null: the farthest pose")] = None


class KeyParameters(Stage):
    id = "key-parameters"
    version = "1"
    description = ("Eqs. 18–22 (Table 2): L_M = f_M z / (z − f_M), D_M = D_m / L_m (L_M + L_m), f_m = F_MLA D_m, with z "
                   "from a calibration pose; beside the paper's printed values and its own inputs, flagging where they "
                   "disagree (eq. 20 gives D_M ≈ 82 mm from Table 2's D_m = 0.20 mm, not 8.20 mm).")
    Params = KeyParams
    inputs = ("calibration",)
    metadata_keys = ()
    group_stage = True
    group_kinds = (POSES_KIND,)

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.calibration.keyparams import PAPER_TABLE2, key_parameters, paper_check

        cal = inputs["calibration"]
        poses = [str(p) for p in cal["pose"].values]
        centres = np.asarray(cal["board_centre_mm"].values)
        pose = params.pose or poses[int(np.argmax(centres[:, 2]))]
        if pose not in poses:
            raise ValueError(f"key-parameters: pose {pose!r} is not in the calibration ({', '.join(poses)})")
        z = float(centres[poses.index(pose), 2])
        ours = key_parameters(f_M=params.f_M_mm, z=z, D_m=params.D_m_mm, L_m=params.L_m_mm, F_MLA=params.F_MLA)
        check = paper_check()
        names = [r["parameter"] for r in check]
        return xr.Dataset(
            {"from_calibration_mm": ("parameter", [ours[n] for n in names]),
             "from_table2_inputs_mm": ("parameter", [r["from_table2_inputs_mm"] for r in check]),
             "paper_mm": ("parameter", [np.nan if r["paper_mm"] is None else r["paper_mm"] for r in check]),
             "with_D_m_0p020_mm": ("parameter", [r["with_D_m_0.020_mm"] for r in check]),
             "paper_agrees": ("parameter", [bool(r["agrees"]) for r in check]),
             "z_mm": ((), z)},
            coords={"parameter": names},
            attrs=json_attr({"pose": pose, "inputs": {"f_M_mm": params.f_M_mm, "D_m_mm": params.D_m_mm,
                                                      "L_m_mm": params.L_m_mm, "F_MLA": params.F_MLA},
                             "paper_table2": PAPER_TABLE2,
                             "note": "eq. 20 with Table 2's D_m = 0.20 mm gives D_M ≈ 82 mm; the printed 8.20 mm "
                                     "follows from D_m = 0.020 mm (the Illum's 20 µm lenslets)"}))

    def summarize(self, ds, ctx):
        out = []
        for n in ds["parameter"].values:
            row = ds.sel(parameter=n)
            paper = float(row["paper_mm"])
            flag = "" if bool(row["paper_agrees"]) else " ← the paper's value disagrees with its equation"
            out.append(f"{n}: {float(row['from_calibration_mm']):.3f} mm at z = {float(ds['z_mm']):.1f} mm; "
                       f"Table 2 inputs {float(row['from_table2_inputs_mm']):.3f} mm, printed "
                       f"{'—' if np.isnan(paper) else f'{paper:.2f}'} mm{flag}")
        return out
