"""Pipeline + catalog + registry → a plan of (capture × stage) nodes in topological order.

Every problem is collected with its ``file:line:col`` and key path before failing, with a
did-you-mean for unknown plugins, stages, inputs, params and captures.
"""

from __future__ import annotations

import dataclasses
import graphlib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from lfgraph.config.aliases import PIPELINE_RENAMES, ConfigDeprecationWarning, read_renamed_keys
from lfgraph.config.errors import ConfigError, ConfigErrors
from lfgraph.config.models import SOURCE_NODE, PipelineSpec, StageSpec, name_problem, validate_model
from lfgraph.config.yamlpos import PositionedYaml, load_yaml
from lfgraph.core.errors import did_you_mean
from lfgraph.core.objectpath import as_path
from lfgraph.core.fingerprint import FingerprintError, named_paths, node_fingerprint, select_metadata, size_problem
from lfgraph.plan.catalog import (check_metadata_values, check_per_capture_names, check_readers, display_path,
                                  load_catalog, select_captures)
from lfgraph.plan.codeid import code_identity
from lfgraph.plan.groups import GroupLayout, group_key, layout_groups, members_fingerprint, resolve_members
from lfgraph.plugins.metadata import declared_view
from lfgraph.plugins.registry import Registry
from lfgraph.plugins.stage import Params, Reader, Stage, StageContext
from lfgraph.store.location import UnsupportedWorkdir, resolve_workdir

#: The workdir's folder of content-addressed caches shared by all nodes (``StageContext.cache_dir``);
#: a leading dot, so no capture (names never start with '.') can collide with it.
CACHE_DIR = ".lfgraph-cache"


@dataclass(frozen=True)
class NodeTask:
    """Everything a worker needs to compute one node: plain, picklable data."""

    capture: str
    node: str
    stage: Stage
    params: Params
    inputs: dict[str, str]  # input name → upstream node name
    fingerprint: str
    store: Path
    input_stores: dict[str, Path | dict[str, Path]]  # a group stage's per-capture input: member → store
    context: StageContext
    error: str = ""  # a problem found while planning (e.g. a reader's files are unreadable)
    upstream: tuple[tuple[str, str], ...] = ()  # the (capture, node) task keys this task waits for
    code: dict = field(default_factory=dict)  # lfgraph.plan.codeid.code_identity of the stage (provenance)
    #: ``False`` (pipeline ``persist: false``): the output is passed on in memory, never stored
    persist: bool = True
    #: the not-persisted nodes this one reads, by their (never written) store path
    transient: dict[str, "NodeTask"] = field(default_factory=dict)
    #: for a node that is not persisted: the stored nodes reading it, directly or through other
    #: not-persisted nodes (it is computed only when one of them is not up to date)
    consumers: tuple["StoredNode", ...] = ()


@dataclass(frozen=True)
class StoredNode:
    """What deciding whether a stored node is up to date needs."""

    store: Path
    fingerprint: str
    artifact_dir: Path


@dataclass
class Plan:
    """The compiled pipeline."""

    pipeline_file: Path
    workdir: Path
    captures: list[str]
    node_order: list[str]  # pipeline node names incl. "source", toposorted
    tasks: dict[tuple[str, str], NodeTask] = field(default_factory=dict)  # in dependency order
    sinks: list[str] = field(default_factory=list)
    groups: GroupLayout = field(default_factory=GroupLayout)
    #: stage class → the distribution that provides it (part of every fingerprint)
    distributions: dict[type, str] = field(default_factory=dict)
    #: stage class → its code identity (computed once per plan, for the stages it uses)
    codes: dict[type, dict] = field(default_factory=dict)
    #: the pipeline's ``storage_options:`` (fsspec options of URLs: workdir and captures); never shown
    storage_options: dict = field(default_factory=dict, repr=False)


def _spec_workdir(spec: PipelineSpec, doc, base: Path, errors: list[ConfigError]):
    """The pipeline's own ``workdir:`` (a folder or a location on object storage); a URL lfgraph cannot use is an error
    located at the key (see :func:`lfgraph.store.location.resolve_workdir`)."""
    try:
        return resolve_workdir(spec.workdir, base, spec.storage_options)
    except UnsupportedWorkdir as exc:
        errors.append(doc.error(("workdir",), str(exc)))
        return None


def compile_pipeline(pipeline_file: str | Path, registry: Registry, *,
                     captures: list[str] | None = None, workdir: str | Path | None = None,
                     sources: list[str] | None = None) -> Plan:
    """Load, validate and compile a pipeline file.

    Parameters
    ----------
    pipeline_file : path
        The pipeline YAML.
    registry : Registry
        Stages and readers from the loaded plugins.
    captures : list of str, keyword-only, optional
        Override the pipeline's selection of captures.
    workdir : path, keyword-only, optional
        Override the pipeline's workdir.
    sources : list of str, keyword-only, optional
        The old name of ``captures`` (a ``ConfigDeprecationWarning``; it goes in the next release).

    Raises
    ------
    ConfigErrors
        With every problem found, each located in its file.
    """
    if sources is not None:
        warnings.warn("compile_pipeline(sources=...) is the old name of captures=...; it goes in the next release",
                      ConfigDeprecationWarning, stacklevel=2)
        captures = sources if captures is None else captures
    pipeline_file = Path(pipeline_file)
    doc = load_yaml(pipeline_file, display=display_path(pipeline_file))
    errors: list[ConfigError] = []
    read_renamed_keys(doc, PIPELINE_RENAMES, errors)
    spec = validate_model(PipelineSpec, doc.data, doc, (), errors)
    if spec is None:
        raise ConfigErrors(errors)
    base = pipeline_file.resolve().parent
    catalog_file = (base / spec.catalog).resolve()
    cat_errors: list[ConfigError] = []
    cat_doc, catalog = load_catalog(catalog_file, cat_errors)
    if cat_doc is None:
        errors.append(doc.error(("catalog",), f"cannot load catalog {spec.catalog!r}"))
    errors.extend(cat_errors)

    stages = _check_stages(spec, doc, registry, errors)
    order = _toposort(spec, doc, errors)
    members = resolve_members(spec, doc, catalog, errors)
    selected = select_captures(spec, doc, catalog, captures, catalog_file, errors,
                               default=_union(members) if spec.groups else None)
    readers = check_readers(selected, catalog, cat_doc, registry, catalog_file.parent, errors)
    check_per_capture_names(spec, doc, catalog, errors)
    check_metadata_values(selected, catalog, cat_doc, errors)
    layout = layout_groups(spec, doc, {n: v[0] for n, v in stages.items()}, order, members, selected, errors)
    _check_persist(spec, doc, errors)
    workdir = resolve_workdir(workdir, Path.cwd(), spec.storage_options) if workdir else _spec_workdir(spec, doc, base, errors)
    if errors:
        raise ConfigErrors(errors)

    plan = Plan(pipeline_file, workdir,
                selected, order, groups=layout, storage_options=dict(spec.storage_options),
                distributions={cls: dist for known in registry.providers.values() for dist, _, cls in known})
    consumed = {up for s in spec.stages.values() for up in s.inputs.values()}
    plan.sinks = [n for n in order if n != SOURCE_NODE and n not in consumed]
    metadata = {c: catalog.captures[c].metadata for c in selected}
    for node in order:
        if layout.is_group_node(node):
            _plan_group_node(plan, node, stages, spec, metadata, catalog_file.parent)
            continue
        for capture in layout.scope[node]:
            _plan_capture_node(plan, capture, node, readers[capture], stages, spec, metadata[capture],
                               catalog_file.parent)
    _link_consumers(plan)
    return plan


def _check_persist(spec: PipelineSpec, doc: PositionedYaml, errors: list[ConfigError]) -> None:
    """``persist: false`` only where another node reads the output (else it would be lost)."""
    consumed = {up for s in spec.stages.values() for up in s.inputs.values()}
    for name, stage_spec in spec.stages.items():
        if not stage_spec.persist and name not in consumed:
            errors.append(doc.error(("stages", name, "persist"),
                                    f"no node reads {name!r}: a node that is not persisted must be an input of "
                                    f"another node (its output would be lost); remove 'persist: false'"))


def _link_consumers(plan: Plan) -> None:
    """Give every not-persisted task the stored tasks that read it (through not-persisted ones too)."""
    readers: dict[tuple[str, str], list[tuple[str, str]]] = {}
    for key, task in plan.tasks.items():
        for up in task.upstream:
            readers.setdefault(up, []).append(key)

    def stored(key, seen):
        out = []
        for reader in readers.get(key, []):
            if reader in seen:
                continue
            seen.add(reader)
            task = plan.tasks[reader]
            out += stored(reader, seen) if not task.persist else [
                StoredNode(task.store, task.fingerprint, task.context.artifact_dir)]
        return out

    for key, task in plan.tasks.items():
        if not task.persist:
            plan.tasks[key] = dataclasses.replace(task, consumers=tuple(stored(key, set())))


def _union(members: dict[str, list[str]]) -> list[str]:
    return list(dict.fromkeys(m for group in members.values() for m in group))


def _check_stages(spec: PipelineSpec, doc: PositionedYaml, registry: Registry,
                  errors: list[ConfigError]) -> dict[str, tuple[Stage, Params, dict[str, Params]]]:
    """Validate every stage: plugin, params, per-capture param overrides and inputs."""
    out = {}
    if SOURCE_NODE in spec.stages:
        errors.append(doc.error(("stages", SOURCE_NODE), f"{SOURCE_NODE!r} is reserved for the capture's reader"))
    for name, stage_spec in spec.stages.items():
        path = ("stages", name)
        problem = name_problem(name)
        if problem:
            errors.append(doc.error(path, problem))
        try:
            cls = registry.stage(stage_spec.plugin)
        except KeyError as exc:
            errors.append(doc.error(path + ("plugin",), exc.args[0]))
            continue
        try:
            stage = cls()
        except Exception as exc:  # noqa: BLE001 - a plugin bug is reported, not a traceback
            errors.append(doc.error(path + ("plugin",), f"stage {cls.id!r} cannot be created: "
                                                        f"{type(exc).__name__}: {exc}"))
            continue
        params = validate_model(cls.Params, stage_spec.params, doc, path + ("params",), errors)
        overrides = {}
        for capture, extra in stage_spec.per_capture.items():
            merged = {**stage_spec.params, **extra}
            # inherited keys were checked with `params`: report only what this override sets
            overrides[capture] = validate_model(cls.Params, merged, doc, path + ("per_capture", capture), errors,
                                                only_keys=set(extra))
        _check_inputs(name, stage_spec, stage, spec, doc, errors)
        if params is not None and None not in overrides.values():
            out[name] = (stage, params, overrides)
    return out


def _check_inputs(name: str, stage_spec: StageSpec, stage: Stage, spec: PipelineSpec,
                  doc: PositionedYaml, errors: list[ConfigError]) -> None:
    path = ("stages", name, "inputs")
    allowed = set(stage.inputs) | set(stage.optional_inputs)
    for input_name, upstream in stage_spec.inputs.items():
        if input_name not in allowed and not stage.variadic_inputs:
            errors.append(doc.error(path + (input_name,),
                                    f"stage {stage.id!r} has no input {input_name!r}{did_you_mean(input_name, allowed)}"
                                    f" (inputs: {', '.join(sorted(allowed)) or 'none'})"))
        if upstream != SOURCE_NODE and upstream not in spec.stages:
            known = [SOURCE_NODE, *spec.stages]
            errors.append(doc.error(path + (input_name,),
                                    f"unknown node {upstream!r}{did_you_mean(upstream, known)} "
                                    f"(use {SOURCE_NODE!r} or a stage name)"))
    for required in stage.inputs:
        if required not in stage_spec.inputs:
            errors.append(doc.error(path if stage_spec.inputs else ("stages", name),
                                    f"stage {stage.id!r} needs input {required!r}"))


def _toposort(spec: PipelineSpec, doc: PositionedYaml, errors: list[ConfigError]) -> list[str]:
    graph = {SOURCE_NODE: set()}
    for name, s in spec.stages.items():
        graph[name] = {u for u in s.inputs.values() if u == SOURCE_NODE or u in spec.stages}
    try:
        return list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as exc:
        cycle = exc.args[1]
        shown = [f"{n} (over group {spec.stages[n].group})" if n in spec.stages and spec.stages[n].group else n
                 for n in reversed(cycle)]
        errors.append(doc.error(("stages", cycle[0], "inputs"), "cycle: " + " → ".join(shown)))
        return []


def _plan_capture_node(plan: Plan, capture: str, node: str, reader, stages, spec, metadata: dict,
                       catalog_dir: Path) -> None:
    """One per-capture task; an input fed by a group node reads that group's store."""
    persist = True
    if node == SOURCE_NODE:
        stage, params = reader
        inputs: dict[str, str] = {}
    else:
        persist = spec.stages[node].persist
        stage, default, overrides = stages[node]
        params = overrides.get(capture, default)
        inputs = dict(spec.stages[node].inputs)
    upstream = {name: _upstream_key(plan, capture, up) for name, up in inputs.items()}
    metadata = select_metadata(metadata, stage.metadata_keys)  # what it declares it reads, no more
    ctx = StageContext(capture=capture, node=node, metadata=declared_view(metadata, stage),
                       artifact_dir=plan.workdir / capture / f"{node}.files", catalog_dir=catalog_dir,
                       cache_dir=plan.workdir / CACHE_DIR, storage_options=plan.storage_options)
    _add_task(plan, (capture, node), stage, params, ctx, _Wiring(
        inputs, input_fps={name: plan.tasks[key].fingerprint for name, key in upstream.items()},
        input_stores={name: plan.tasks[key].store for name, key in upstream.items()},
        upstream=tuple(dict.fromkeys(upstream.values())), metadata=metadata, persist=persist))


def _upstream_key(plan: Plan, capture: str, node: str) -> tuple[str, str]:
    if plan.groups.is_group_node(node):
        return group_key(plan.groups.node_group[node]), node
    return capture, node


def _plan_group_node(plan: Plan, node: str, stages, spec, metadata: dict[str, dict], catalog_dir: Path) -> None:
    """The one task of a group node: per-capture inputs bring every member's store and fingerprint."""
    group = plan.groups.node_group[node]
    members = plan.groups.members[group]
    key = group_key(group)
    stage, params, _ = stages[node]
    inputs = dict(spec.stages[node].inputs)
    input_fps, input_stores, upstream = {}, {}, []
    for name, up in inputs.items():
        if plan.groups.is_group_node(up):
            up_key = _upstream_key(plan, key, up)
            input_fps[name], input_stores[name] = plan.tasks[up_key].fingerprint, plan.tasks[up_key].store
            upstream.append(up_key)
            continue
        keys = {m: (m, up) for m in members}
        input_fps[name] = members_fingerprint({m: plan.tasks[k].fingerprint for m, k in keys.items()})
        input_stores[name] = {m: plan.tasks[k].store for m, k in keys.items()}
        upstream += keys.values()
    member_metadata = {m: select_metadata(metadata[m], stage.metadata_keys) for m in members}
    ctx = StageContext(capture=key, node=node, artifact_dir=plan.workdir / key / f"{node}.files",
                       catalog_dir=catalog_dir, cache_dir=plan.workdir / CACHE_DIR, group=group,
                       members=tuple(members), metadata=declared_view({}, stage),
                       member_metadata={m: declared_view(md, stage, member=m) for m, md in member_metadata.items()})
    _add_task(plan, (key, node), stage, params, ctx, _Wiring(
        inputs, input_fps=input_fps, input_stores=input_stores, upstream=tuple(dict.fromkeys(upstream)),
        metadata={"members": member_metadata}, persist=spec.stages[node].persist))


@dataclass(frozen=True)
class _Wiring:
    """What feeds one node: its inputs (input name → upstream node) with their fingerprints and
    stores, the task keys it waits for, the metadata that joins its key, whether it is stored."""

    inputs: dict[str, str]
    input_fps: dict[str, str]
    input_stores: dict
    upstream: tuple
    metadata: dict
    persist: bool = True


def _add_task(plan: Plan, key: tuple[str, str], stage: Stage, params: Params, ctx: StageContext,
              wiring: _Wiring) -> None:
    """Add the node's :class:`NodeTask`, its fingerprint computed (or the error that prevents it)."""
    try:
        files, error = stage.source_files(params, ctx), ""
    except Exception as exc:  # noqa: BLE001 - this capture fails at run time, the others run
        files, error = [], f"{type(exc).__name__}: {exc}"
    # the providing distribution is part of the key: another package's stage of the same id and
    # version never reuses this one's stores
    dist = plan.distributions.get(type(stage), "?")
    if type(stage) not in plan.codes:  # the stage's own code, so an edited kernel is never reused
        plan.codes[type(stage)] = code_identity(type(stage), distribution=dist)
    code = plan.codes[type(stage)]
    if isinstance(stage, Reader) and not error:
        # every existing file or folder the catalog args name, by content, whatever the reader
        # declares (after its own checks in source_files passed)
        files = list(dict.fromkeys([*map(as_path, files), *named_paths(
            params.model_dump(mode="json"), base=ctx.catalog_dir, storage_options=ctx.storage_options)]))
        error = size_problem(files, type(stage).size_bound, reader=stage.id)  # before any is hashed
        files = [] if error else files
    try:
        fp = node_fingerprint(stage_id=f"{dist}:{stage.id}", version=stage.version,
                              params=params.model_dump(mode="json"), inputs=wiring.input_fps, files=files,
                              metadata=wiring.metadata, code={k: code[k] for k in ("distribution", "version", "digest")})
    except (FingerprintError, OSError) as exc:
        fp, error = "", error or f"{type(exc).__name__}: {exc}"
    capture, node = key
    transient = {str(plan.tasks[up].store): plan.tasks[up] for up in wiring.upstream if not plan.tasks[up].persist}
    plan.tasks[key] = NodeTask(capture, node, stage, params, wiring.inputs, fp, plan.workdir / capture / f"{node}.zarr",
                               wiring.input_stores, ctx, error, wiring.upstream, code, persist=wiring.persist,
                               transient=transient)
