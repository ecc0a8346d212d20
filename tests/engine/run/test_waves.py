"""A batch in waves (``lfgraph run --max-in-flight N``): real runs of 12 cheap captures.

A third-party plugin installed for the test: a reader whose light field is ``seed`` everywhere
and which, on starting, records its capture in a folder and counts the captures started and not
yet ended; a per-capture stage whose ``(roi,)`` figure is the mean (so ``results.csv`` carries
it) and which records its capture ended; a group stage listing the members it saw. The truths
come from outside the code under test: the seeds in the catalog, the catalog's capture names,
the marker files the stages wrote, and the unbounded run of the same pipeline.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import xarray as xr

from lfgraph.cli import main

PLUGIN = textwrap.dedent('''
    import os
    from pathlib import Path

    import numpy as np
    import xarray as xr

    from lfgraph import Params, Reader, Stage, hookimpl
    from lfgraph.model import make_light_field


    class CheapParams(Params):
        seed: int = 0
        marks: str = ""
        kill: str = ""  # if this file exists: remove it and SIGKILL this process (the lfgraph run)


    class Cheap(Reader):
        id = "wave-cheap"
        version = "1"
        description = "a constant light field, its capture's start recorded"
        Params = CheapParams

        def run(self, inputs, params, ctx):
            marks = Path(params.marks)
            (marks / f"{ctx.capture}.start").touch()
            started = {p.stem for p in marks.glob("*.start")}
            ended = {p.stem for p in marks.glob("*.end")}
            (marks / f"{ctx.capture}.inflight").write_text(str(len(started - ended)))
            if params.kill and os.path.exists(params.kill):
                os.unlink(params.kill)
                os.kill(os.getpid(), 9)
            return make_light_field(np.full((2, 2, 3, 4, 1), float(params.seed)))


    class EndParams(Params):
        marks: str = ""


    class End(Stage):
        id = "wave-end"
        version = "1"
        description = "the light field's mean per ROI, its capture's end recorded"
        Params = EndParams
        inputs = ("lf",)

        def run(self, inputs, params, ctx):
            mean = float(inputs["lf"]["lf"].mean())
            with open(Path(params.marks) / f"{ctx.capture}.end", "w") as f:
                f.write("1")
            with open(Path(params.marks) / f"{ctx.capture}.ran", "a") as f:
                f.write("1")
            return xr.Dataset({"mean": ("roi", np.array([mean, 2 * mean]))}, coords={"roi": ["a", "b"]})


    class Members(Stage):
        id = "wave-members"
        version = "1"
        description = "the members a group stage saw and their means"
        inputs = ("m",)
        group_stage = True
        min_members = 1

        def run(self, inputs, params, ctx):
            names = sorted(inputs["m"])
            means = [float(inputs["m"][n]["mean"].sel(roi="a")) for n in names]
            return xr.Dataset({"mean": ("member", np.array(means))}, coords={"member": names})


    @hookimpl
    def lfgraph_register_readers(register):
        register(Cheap)


    @hookimpl
    def lfgraph_register_stages(register):
        register(End)
        register(Members)
''')

N = 12
CAPTURES = [f"cap-{i:02d}" for i in range(N)]


@pytest.fixture
def project(tmp_path, install_plugin, monkeypatch):
    install_plugin("waveplug", {"waveplug": "waveplug"}, {"waveplug": PLUGIN})
    from lfgraph.plugins.loading import default_plugins

    default_plugins.cache_clear()
    marks, kill = tmp_path / "marks", tmp_path / "kill-armed"
    marks.mkdir()
    # only cap-06 may kill the run (when the test arms it)
    lines = ["captures:"] + [f"  {c}: {{driver: wave-cheap, args: {{seed: {i + 1}, marks: '{marks}', "
                            f"kill: '{kill if i == 6 else ''}'}}}}" for i, c in enumerate(CAPTURES)]
    (tmp_path / "catalog.yaml").write_text("\n".join(lines) + "\n")
    (tmp_path / "p.yaml").write_text(
        "catalog: catalog.yaml\nworkdir: work\ngroups:\n  all: {glob: 'cap-*'}\nstages:\n"
        f"  end: {{plugin: wave-end, inputs: {{lf: source}}, params: {{marks: '{marks}'}}}}\n"
        "  members: {plugin: wave-members, group: all, inputs: {m: end}}\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path, marks, kill


def _run(proj: Path, work: str, *extra: str) -> int:
    return main(["run", str(proj / "p.yaml"), "--no-progress", "--workdir", str(proj / work), *extra])


def _csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _clear(marks: Path) -> None:
    for p in marks.iterdir():
        p.unlink()


def test_waves_give_the_unbounded_runs_results_and_bound_the_captures_in_flight(project):
    proj, marks, _ = project
    assert _run(proj, "one-graph", "--scheduler", "threads") == 0
    _clear(marks)
    assert _run(proj, "waves", "--scheduler", "threads", "--max-in-flight", "2") == 0
    one, waves = proj / "one-graph", proj / "waves"
    assert (one / "results.csv").read_text() == (waves / "results.csv").read_text()
    rows = _csv(waves / "results.csv")
    means = {r["capture"]: float(r["end.mean"]) for r in rows if r["roi"] == "a"}
    assert means == {c: float(i + 1) for i, c in enumerate(CAPTURES)}  # the catalog's seeds
    inflight = [int((marks / f"{c}.inflight").read_text()) for c in CAPTURES]
    assert 1 <= max(inflight) <= 2, inflight
    group = xr.open_zarr(waves / "_groups" / "all" / "members.zarr")
    assert list(group["member"].values) == CAPTURES  # the group stage saw every member
    assert list(group["mean"].values) == [float(i + 1) for i in range(N)]
    for c in CAPTURES:
        assert xr.open_zarr(one / c / "end.zarr")["mean"].equals(xr.open_zarr(waves / c / "end.zarr")["mean"])


def test_waves_on_a_local_cluster_bound_the_captures_in_flight(project):
    proj, marks, _ = project
    assert _run(proj, "cluster", "--workers", "2", "--max-in-flight", "3") == 0
    inflight = [int((marks / f"{c}.inflight").read_text()) for c in CAPTURES]
    assert 1 <= max(inflight) <= 3, inflight
    rows = _csv(proj / "cluster" / "results.csv")
    assert [r["capture"] for r in rows if r["roi"] == "a"] == CAPTURES
    group = xr.open_zarr(proj / "cluster" / "_groups" / "all" / "members.zarr")
    assert list(group["member"].values) == CAPTURES


@pytest.mark.parametrize("bad", ["0", "-3", "two"])
def test_a_bad_max_in_flight_is_one_clear_error(project, bad, capsys):
    proj, marks, _ = project
    with pytest.raises(SystemExit) as exc:
        _run(proj, "bad", "--max-in-flight", bad)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--max-in-flight" in err and ("at least 1" in err or "not a whole number" in err), err
    assert not (proj / "bad").exists() and not list(marks.iterdir())  # nothing ran


def test_the_api_refuses_a_bad_max_in_flight_before_anything_runs(project):
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.plugins.loading import default_plugins
    from lfgraph.run.execute import run_plan
    from lfgraph.run.schedulers import ClusterOptions

    proj, marks, _ = project
    plan = compile_pipeline(proj / "p.yaml", default_plugins().registry, workdir=proj / "api")
    with pytest.raises(ValueError, match="max-in-flight.*≥ 1, got 0"):
        run_plan(plan, progress=False, cluster=ClusterOptions(max_in_flight=0))
    assert not (proj / "api").exists() and not list(marks.iterdir())


def test_a_batch_killed_mid_wave_resumes_with_only_the_unfinished_captures(project):
    proj, marks, kill = project
    kill.touch()  # cap-06, in the 4th wave of two, SIGKILLs the run: nothing tidies up
    env = dict(os.environ)
    cmd = [sys.executable, "-m", "lfgraph", "run", str(proj / "p.yaml"), "--no-progress", "--workdir",
           str(proj / "work"), "--scheduler", "synchronous", "--max-in-flight", "2"]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=proj, timeout=300)
    assert first.returncode == -signal.SIGKILL, first.stderr
    finished = {p.stem for p in marks.glob("*.end")}
    # three waves of two done; cap-06 killed the run (cap-07, beside it, may have finished)
    assert set(CAPTURES[:6]) <= finished <= set(CAPTURES[:6] + CAPTURES[7:8]), finished
    assert all((proj / "work" / c / "end.zarr").is_dir() for c in finished)
    assert not (proj / "work" / "_groups" / "all" / "members.zarr").exists()
    rows = _csv(proj / "work" / "results.csv")  # the streamed file: valid, finished captures only
    assert rows and {r["capture"] for r in rows} <= finished
    assert all(float(r["end.mean"]) == CAPTURES.index(r["capture"]) + 1 for r in rows if r["roi"] == "a")
    _clear(marks)
    second = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=proj, timeout=300)
    assert second.returncode == 0, second.stderr
    assert {p.stem for p in marks.glob("*.ran")} == set(CAPTURES) - finished  # only the unfinished ran
    rows = _csv(proj / "work" / "results.csv")
    assert [r["capture"] for r in rows if r["roi"] == "a"] == CAPTURES
    group = xr.open_zarr(proj / "work" / "_groups" / "all" / "members.zarr")
    assert list(group["member"].values) == CAPTURES
