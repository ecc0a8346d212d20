"""Kernel: the key camera parameters of the seed paper's eqs. 18–22 (Table 2), and where its numbers disagree.

* eqs. 18–19: ``1/f_M = 1/z + 1/L_M`` → ``L_M = f_M·z / (z − f_M)`` (main lens to MLA);
* eq. 20: ``D_M = (D_m / L_m)·(L_M + L_m)`` (main-lens diameter, similar triangles through a
  microlens);
* eqs. 21–22: ``F_MLA = f_m / D_m`` → ``f_m = F_MLA·D_m`` (microlens focal length).

Table 2 gives f_M = 18.80 mm, z = 835.68 mm, L_m = 0.047 mm, D_m = 0.20 mm and lists
L_M = 19.24 mm (eq. 19 gives 19.233 mm: agrees) and D_M = 8.20 mm — but eq. 20 with D_m = 0.20
mm gives 82.0 mm. D_M = 8.20 mm is what eq. 20 gives with D_m = 0.020 mm, the Illum's real
20 µm lenslet pitch: Table 2's D_m is off by a factor 10. Likewise f_m = F_MLA·D_m = 0.40 mm
with Table 2's D_m, 0.040 mm with 20 µm — the latter close to L_m = 0.047 mm, as a plenoptic
1.0 camera has its sensor in the microlenses' focal plane.
"""

from __future__ import annotations

#: Table 2 of the seed paper (mm), and F_MLA of the Lytro Illum (ref. 84).
PAPER_TABLE2 = {"f_M": 18.80, "D_M": 8.20, "z": 835.68, "L_M": 19.24, "L_m": 0.047, "D_m": 0.20}
PAPER_F_MLA = 2.0


def key_parameters(*, f_M: float, z: float, D_m: float, L_m: float, F_MLA: float = PAPER_F_MLA) -> dict[str, float]:
    """``L_M``, ``D_M``, ``f_m`` (mm) from eqs. 19, 20, 22."""
    if z <= f_M:
        raise ValueError(f"z = {z} mm must exceed f_M = {f_M} mm (eq. 19)")
    l_main = f_M * z / (z - f_M)
    return {"L_M": l_main, "D_M": D_m / L_m * (l_main + L_m), "f_m": F_MLA * D_m}


def paper_check() -> list[dict]:
    """Table 2's inputs through eqs. 19–22 beside its printed values (and with D_m = 0.020 mm)."""
    t = PAPER_TABLE2
    ours = key_parameters(f_M=t["f_M"], z=t["z"], D_m=t["D_m"], L_m=t["L_m"])
    tenth = key_parameters(f_M=t["f_M"], z=t["z"], D_m=t["D_m"] / 10, L_m=t["L_m"])
    rows = []
    for name, eq in (("L_M", "19"), ("D_M", "20"), ("f_m", "22")):
        printed = t.get(name)
        agrees = printed is None or abs(ours[name] - printed) <= 0.01 * abs(printed) + 0.01
        rows.append({"parameter": name, "equation": eq, "from_table2_inputs_mm": ours[name],
                     "paper_mm": printed, "with_D_m_0.020_mm": tenth[name], "agrees": agrees})
    return rows
