"""The tuning of the depth-map estimate (no heavy imports: the stage module reads the defaults)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

DATA_COSTS = ("gradient", "colour")


@dataclass(frozen=True)
class DepthSettings:
    """Tuning of :func:`estimate_alpha_map`.

    Defaults measured on HCI antinous and checked on HCI 2013 buddha (see README).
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
    paths: int = 4
    guided_radius: int = 0
    guided_eps: float = 1e-4
