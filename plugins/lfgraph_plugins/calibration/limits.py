"""Calibration limits shared by the kernels and the stages (numpy-free: read when plugins register)."""

#: Unknowns: fx, fy, cx, cy, k1, k2 (+ 6 per pose); Zhang needs ≥ 3 views of a plane for a
#: general K (2 with a known principal point).
MIN_POSES = 3
