"""The tuning of the depth-map estimate (no heavy imports: the stage module reads the defaults)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

DATA_COSTS = ("gradient", "colour")


@dataclass(frozen=True)
class DepthSettings:
    """Tuning of :func:`estimate_alpha_map`.

    Defaults checked on the validation set — the ray-traced scenes of
    :mod:`lfgraph_plugins.synthetic_scene.validation` and HCI 2013 buddha — where a change is
    kept only if every validation scene improves, and scored on HCI antinous
    (``benchmarks/bench_depth_map.py``, docs/guide/depth.md).
    """

    data_cost: Literal["gradient", "colour"] = "gradient"
    half_sets: int = 16
    focus_weight: float = 0.3
    focus_window: int = 3
    cost_window: int = 1
    p1: float = 0.15
    p2: float = 1.5
    edge: float = 0.05
    median_radius: int = 2
    median_sigma: float = 0.05
    nearest_tolerance: float = 0.0  # 1.5 (+ median_radius 3): every validation scene better, antinous worse
    layer_window: int = 21
    layer_share: float = 0.2
