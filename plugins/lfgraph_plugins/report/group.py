"""The group form of ``html-report``: one page over a group's members.

Run with ``group: NAME``, the report gets each input fed by a per-capture node as ``{member:
Dataset}`` and each input fed by a group node as one Dataset (:mod:`lfgraph.plan.groups`). The
page holds the group's members and their α per ROI at a glance, the group nodes' results (a
calibration, a depth model and its figures …) as generic sections and the paper tables mapped to
them, then every member's own card and inputs, as a per-capture report would show them.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from lfgraph_plugins.report.card import find_search
from lfgraph_plugins.report.html import esc, fmt, table
from lfgraph_plugins.report.sections import capture_blocks, input_blocks


def split_inputs(inputs: dict, members: tuple[str, ...]) -> tuple[dict[str, dict[str, xr.Dataset]], dict[str, xr.Dataset]]:
    """``(per member: {input: Dataset}, group inputs: {input: Dataset})`` of a group report's inputs."""
    shared = {n: v for n, v in inputs.items() if isinstance(v, xr.Dataset)}
    per_capture = [n for n in inputs if n not in shared]
    return {m: {n: inputs[n][m] for n in per_capture} for m in members}, shared


def group_blocks(inputs: dict, params, ctx) -> tuple[list[str], list[str]]:
    """The page's blocks and section titles for the group ``ctx.group``.

    Raises
    ------
    ValueError
        ``params.paper`` names an input the report does not have.
    """
    missing = [n for n in params.paper if n not in inputs]
    if missing:
        raise ValueError(f"html-report: params.paper names input {missing[0]!r}, which is not an input "
                         f"(inputs: {sorted(inputs)})")
    members = tuple(ctx.members)
    per_member, shared = split_inputs(inputs, members)
    blocks = [f"<section class='group'><h2>Group {esc(ctx.group)}</h2>",
              f"<p class='meta'>{len(members)} members: {esc(', '.join(members))}</p>", overview(per_member),
              "</section>"]
    titles = [f"group: {ctx.group}"]
    own = params.model_copy(update={"paper": {n: k for n, k in params.paper.items() if n in shared}})
    more, more_titles = input_blocks(shared, own, heading=f"Results of the group {ctx.group}")
    blocks, titles = blocks + more, titles + more_titles
    each = params.model_copy(update={"paper": {n: k for n, k in params.paper.items() if n not in shared}})
    for member in members:
        more, more_titles = capture_blocks(member, per_member[member], each)
        blocks, titles = blocks + more, titles + more_titles
    return blocks, titles


def overview(per_member: dict[str, dict[str, xr.Dataset]]) -> str:
    """A table of each member's refined α per ROI (and the ground truth, when known); empty
    when no member has an α search among its inputs."""
    rows, rois = [], []
    for member, inputs in per_member.items():
        found = find_search(inputs)
        if found is None:
            continue
        search = found[1]
        names = [str(r) for r in search["roi"].values]
        rois += [r for r in names if r not in rois]
        alpha = dict(zip(names, np.asarray(search["alpha_refined"].values, float)))
        truth = dict(zip(names, np.asarray(search["alpha_truth"].values, float))) if "alpha_truth" in search else {}
        rows.append((member, alpha, truth))
    if not rows:
        return ""
    body = [[esc(m)] + [_alpha_cell(alpha.get(r, np.nan), truth.get(r, np.nan)) for r in rois] for m, alpha, truth in rows]
    return table("α per member and ROI [px/view] (truth in brackets)", ["member", *rois], body,
                 note="Each member's refined α from its α search; its card below has the curves and crops.")


def _alpha_cell(alpha: float, truth: float) -> str:
    return fmt(alpha, signed=True) + (f" ({fmt(truth, signed=True)})" if np.isfinite(truth) else "")
