"""Whatever a stage raises fails that node only; Ctrl-C stops a run cleanly (real subprocesses)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from lfgraph.cli import main



@pytest.fixture
def fault_project(toy_project, fault_plugin):
    return toy_project


def _pipeline(proj: Path, stage: str) -> Path:
    path = proj / "faults.yaml"
    path.write_text("catalog: catalog.yaml\ncaptures: [cap-a, cap-b, cap-c]\nworkdir: work\nstages:\n"
                    + textwrap.indent(stage, "  ") + "  mean:\n    plugin: toy-mean\n    inputs: {lf: step}\n")
    return path


@pytest.mark.parametrize("what, shown", [("exit0", "SystemExit"), ("exit3", "SystemExit: 3"),
                                         ("keyboard", "KeyboardInterrupt"),
                                         ("generator", "GeneratorExit: closed")])
def test_base_exceptions_fail_the_node_and_its_dependents_only(fault_project, capsys, what, shown):
    stage = f"""\
step:
  plugin: fault-raise
  inputs: {{lf: source}}
  per_capture: {{cap-b: {{what: {what}}}}}
"""
    code = main(["run", str(_pipeline(fault_project, stage)), "--no-progress"])
    out, err = capsys.readouterr()
    assert code == 1, (out, err)
    assert f"FAILED cap-b/step: {shown}" in out
    assert "7 computed, 0 reused, 1 failed, 1 skipped; 2/3 captures ok" in out
    work = fault_project / "work"
    assert (work / "cap-a" / "mean.zarr").is_dir() and (work / "cap-c" / "mean.zarr").is_dir()
    assert not (work / "cap-b" / "step.zarr").exists() and not (work / "cap-b" / "mean.zarr").exists()


def _wait_for(predicate, what: str, timeout: float = 60.0):
    deadline = time.monotonic() + timeout  # bounds a hang only
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def _temporaries(work: Path) -> list[str]:
    """Hidden leftovers; lfgraph's ownership markers and lock files are meant to stay."""
    from lfgraph.store.integrity import MARKER

    return sorted(str(p.relative_to(work)) for p in work.rglob(".*")
                  if p.name != MARKER and not p.name.endswith(".lock"))


@pytest.mark.parametrize("scheduler", ["synchronous", "processes"])
def test_ctrl_c_finishes_running_nodes_prints_the_summary_and_exits_130(fault_project, tmp_path, scheduler):
    started, release = tmp_path / "started", tmp_path / "release"
    started.mkdir()
    stage = f"""\
step:
  plugin: fault-wait
  inputs: {{lf: source}}
  params: {{started: '{started}', release: '{release}'}}
"""
    pipeline = _pipeline(fault_project, stage)
    work = fault_project / "work"
    proc = subprocess.Popen([sys.executable, "-m", "lfgraph", "run", str(pipeline), "--no-progress",
                             "--scheduler", scheduler, "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=fault_project)
    try:
        _wait_for(lambda: any(started.iterdir()) or proc.poll() is not None, "the first capture's stage")
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        # the handler's interrupt file is the event: only then may the running stage(s) finish
        _wait_for(lambda: any(work.glob(".lfgraph-interrupt~*")) or proc.poll() is not None, "the interrupt file")
        release.touch()
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (out, err)
    assert "interrupting: running nodes finish" in err
    first = sorted(p.stem for p in started.iterdir())
    assert 1 <= len(first) <= (1 if scheduler == "synchronous" else 2), first
    assert "node(s) did not start; the ones that had started finished and were stored" in err
    for cap in first:
        assert (work / cap / "step.zarr" / "zarr.json").is_file(), f"{cap}: the running node was stored"
    assert all(not (work / c / "step.zarr").exists() for c in ("cap-a", "cap-b", "cap-c") if c not in first)
    assert _temporaries(work) == [], "no temporary or interrupt file is left"
    assert "computed" in out and "captures ok" in out  # the summary was printed
