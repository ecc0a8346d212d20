"""Groups of captures: membership, the checks of group stages, and which captures each node covers.

A pipeline's ``groups:`` names sets of captures — an explicit list, a glob over capture
names, or a catalog metadata key. A stage with ``group: NAME`` runs once over that group and
sees, for each input fed by a per-capture node, every member's dataset; its store lives at
``{workdir}/_groups/{group}/{node}.zarr``. A stage with ``members_of: NAME`` runs per capture for
that group's members only. A per-capture node covers the captures its per-capture inputs cover
(all selected captures for ``source``), narrowed by ``members_of``; a group node's output may feed
any node. Everything stays one Dask graph: the compiler turns this into tasks.
"""

from __future__ import annotations

import fnmatch
import hashlib
from dataclasses import dataclass, field

from lfgraph.config.errors import ConfigError
from lfgraph.config.models import SOURCE_NODE, CatalogSpec, GroupSpec, PipelineSpec, name_problem
from lfgraph.config.yamlpos import PositionedYaml
from lfgraph.core.fingerprint import canonical_json
from lfgraph.core.errors import did_you_mean

GROUPS_DIR = "_groups"
SELECTORS = ("captures", "glob", "metadata")


def group_key(group: str) -> str:
    """The ``capture`` key (and workdir sub-folder) of a group's nodes: ``_groups/{group}``."""
    return f"{GROUPS_DIR}/{group}"


def members_fingerprint(fingerprints: dict[str, str]) -> str:
    """One digest over every member's fingerprint (member order and names included)."""
    return hashlib.sha256(canonical_json(list(fingerprints.items())).encode()).hexdigest()


@dataclass
class GroupLayout:
    """The resolved groups and the capture set of every per-capture node."""

    members: dict[str, list[str]] = field(default_factory=dict)  # group → selected members
    kinds: dict[str, str] = field(default_factory=dict)
    selectors: dict[str, str] = field(default_factory=dict)  # group → "glob 'cal_*'" (for messages)
    node_group: dict[str, str] = field(default_factory=dict)  # group node → its group
    scope: dict[str, list[str]] = field(default_factory=dict)  # per-capture node → captures

    def is_group_node(self, node: str) -> bool:
        return node in self.node_group


def describe_selector(spec: GroupSpec) -> str:
    if spec.captures is not None:
        return f"captures {spec.captures}"
    if spec.glob is not None:
        return f"glob {spec.glob!r}"
    return f"metadata {spec.metadata!r}"


def resolve_members(spec: PipelineSpec, doc: PositionedYaml, catalog: CatalogSpec | None,
                    errors: list[ConfigError]) -> dict[str, list[str]]:
    """Each group's members over the whole catalog (list order for ``captures``, else catalog order).

    Problems (a selector missing or doubled, an unknown capture, a bad name) are appended to
    ``errors``, located at the group.
    """
    out: dict[str, list[str]] = {}
    if catalog is None:
        return out
    for name, group in spec.groups.items():
        path = ("groups", name)
        problem = name_problem(name)
        if problem:
            errors.append(doc.error(path, problem))
        chosen = [k for k in SELECTORS if getattr(group, k) is not None]
        if len(chosen) != 1:
            errors.append(doc.error(path, f"a group needs exactly one of {', '.join(SELECTORS)}"
                                          f" (got {', '.join(chosen) or 'none'})"))
            continue
        if group.captures is not None:
            members = []
            for i, capture in enumerate(group.captures):
                if capture not in catalog.captures:
                    errors.append(doc.error(path + ("captures", i), f"no capture {capture!r} in the catalog"
                                                                    f"{did_you_mean(capture, catalog.captures)}"))
                elif capture in members:
                    errors.append(doc.error(path + ("captures", i), f"capture {capture!r} is listed twice"))
                else:
                    members.append(capture)
        elif group.glob is not None:
            members = [s for s in catalog.captures if fnmatch.fnmatchcase(s, group.glob)]
        else:
            members = [s for s, src in catalog.captures.items() if _metadata_matches(src.metadata, group.metadata)]
        out[name] = members
    return out


def _metadata_matches(metadata: dict, selector: str | dict) -> bool:
    if isinstance(selector, str):
        return bool(metadata.get(selector))
    return all(key in metadata and metadata[key] == value for key, value in selector.items())


def layout_groups(spec: PipelineSpec, doc: PositionedYaml, stages: dict, order: list[str],
                  members: dict[str, list[str]], selected: list[str],
                  errors: list[ConfigError]) -> GroupLayout:
    """Check the groups and group stages against the selection; compute every node's captures.

    Parameters
    ----------
    stages : dict
        Node name → its :class:`~lfgraph.plugins.stage.Stage` instance (nodes whose plugin failed to
        load are absent and not checked).
    order : list of str
        The toposorted node names (empty after a cycle: the capture sets are then not computed).
    members : dict
        From :func:`resolve_members`.
    selected : list of str
        The selected captures.
    """
    layout = GroupLayout()
    chosen = set(selected)
    for name, group in spec.groups.items():
        if name not in members:
            continue
        layout.kinds[name] = group.kind
        layout.selectors[name] = describe_selector(group)
        layout.members[name] = [m for m in members[name] if m in chosen]
        if not layout.members[name]:
            matched = f" (it matches {', '.join(members[name])}, none selected)" if members[name] else \
                " (it matches no capture of the catalog)"
            errors.append(doc.error(("groups", name), f"group {name!r} is empty{matched}"))
    for node, stage_spec in spec.stages.items():
        _check_stage_groups(node, stage_spec, stages.get(node), spec, doc, layout, errors)
    for node in order:
        if node == SOURCE_NODE:
            layout.scope[node] = list(selected)
        elif node in spec.stages and node not in layout.node_group:
            _scope_node(node, spec, doc, layout, errors)
    for node, group in layout.node_group.items():
        _check_group_inputs(node, group, spec, doc, layout, errors)
    return layout


def _check_stage_groups(node, stage_spec, stage, spec, doc, layout, errors) -> None:
    path = ("stages", node)
    for key in ("group", "members_of"):
        group = getattr(stage_spec, key)
        if group is not None and group not in spec.groups:
            known = list(spec.groups)
            errors.append(doc.error(path + (key,), f"unknown group {group!r}{did_you_mean(group, known)}"
                                                   f" (groups: {', '.join(known) or 'none declared'})"))
    if stage_spec.group is not None and stage_spec.members_of is not None:
        errors.append(doc.error(path + ("members_of",), "a group stage runs once over its group: "
                                                        "members_of applies to per-capture stages only"))
    if stage is None:
        return
    if stage.group_stage and stage_spec.group is None:
        errors.append(doc.error(path, f"stage {stage.id!r} runs once over a group of captures: add "
                                      f"`group: NAME` (groups: {', '.join(spec.groups) or 'none declared'})"))
        return
    if stage_spec.group is None:
        return
    if not (stage.group_stage or stage.group_form):
        errors.append(doc.error(path + ("group",), f"stage {stage.id!r} runs per capture, not over a group"
                                                   f" (to run it for a group's members only, use members_of)"))
        return
    group = stage_spec.group
    if group not in spec.groups:
        return
    layout.node_group[node] = group
    kind = spec.groups[group].kind
    if stage.group_kinds and kind not in stage.group_kinds:
        got = f"a group of kind {kind!r}" if kind else "a group with no kind"
        errors.append(doc.error(path + ("group",), f"stage {stage.id!r} runs over groups of kind "
                                                   f"{' or '.join(map(repr, stage.group_kinds))}; {group!r} is {got}"))
    n = len(layout.members.get(group, []))
    if 0 < n < stage.min_members:
        errors.append(doc.error(path + ("group",), f"stage {stage.id!r} needs at least {stage.min_members} "
                                                   f"captures; group {group!r} has {n}"))
    if stage_spec.per_capture:
        errors.append(doc.error(path + ("per_capture",), "a group stage runs once: per_capture does not apply"))


def _scope_node(node, spec, doc, layout, errors) -> None:
    """The captures of a per-capture node: its per-capture inputs' common captures ∩ members_of."""
    stage_spec = spec.stages[node]
    ups = [(name, up) for name, up in stage_spec.inputs.items()
           if up in layout.scope and up not in layout.node_group]
    restrict = stage_spec.members_of
    if restrict is not None and restrict in layout.members:
        captures = list(layout.members[restrict])
        for name, up in ups:
            missing = [c for c in captures if c not in set(layout.scope[up])]
            if missing:
                errors.append(doc.error(("stages", node, "inputs", name),
                                        f"{up!r} does not run for {_names(missing)} of group {restrict!r}"))
    else:
        captures = list(layout.scope[SOURCE_NODE])
        for _, up in ups:
            captures = [c for c in captures if c in set(layout.scope[up])]
    if not captures and layout.scope[SOURCE_NODE] and not (restrict and restrict not in layout.members):
        errors.append(doc.error(("stages", node), "this stage runs for no capture (its inputs cover "
                                                  "different captures)"))
    layout.scope[node] = captures


def _check_group_inputs(node, group, spec, doc, layout, errors) -> None:
    members = layout.members.get(group, [])
    for name, up in spec.stages[node].inputs.items():
        if up in layout.node_group or up not in layout.scope:
            continue
        missing = [m for m in members if m not in set(layout.scope[up])]
        if missing:
            errors.append(doc.error(("stages", node, "inputs", name),
                                    f"{up!r} does not run for {_names(missing)} of group {group!r}"))


def _names(captures: list[str], limit: int = 5) -> str:
    shown = ", ".join(captures[:limit])
    return shown + (f" … ({len(captures)} in all)" if len(captures) > limit else "")


def describe_groups(layout: GroupLayout) -> list[str]:
    """One line per group for ``lfgraph validate``: kind, selector, members, the nodes over it."""
    lines = []
    for name, members in layout.members.items():
        nodes = [n for n, g in layout.node_group.items() if g == name]
        kind = f" kind {layout.kinds[name]!r}," if layout.kinds.get(name) else ""
        over = f"; group nodes {', '.join(nodes)} → {GROUPS_DIR}/{name}/<node>.zarr" if nodes else ""
        lines.append(f"group {name} ({layout.selectors[name]},{kind} {len(members)} members): "
                     f"{_names(members, 8)}{over}")
    return lines
