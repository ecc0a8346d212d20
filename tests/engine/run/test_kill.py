"""Kills through real processes: a `dask scheduler` + two `dask worker` on 127.0.0.1 with one worker
SIGKILLed in the middle of a stage, and `lfgraph run` itself SIGKILLed mid-stage then rerun.

Every wait is on an event (a file a stage writes when it starts, the scheduler file, a process
exit); the deadlines only bound a hang. The truth is an uninterrupted threads run of the same
pipeline: every store's data must be bit-identical.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import distributed  # noqa: E402,F401 - a required dependency: imported plainly, never skipped

CAPTURES = ("cap-a", "cap-b", "cap-c", "cap-d")
NODES = ("source", "step", "mean")


def _wait_for(predicate, what: str, timeout: float = 90.0):
    deadline = time.monotonic() + timeout  # bounds a hang only: never decides the outcome
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _pipeline(proj: Path, started: Path, release: Path) -> Path:
    # only cap-b's step waits (announcing itself first); the other captures flow through
    path = proj / "kill.yaml"
    path.write_text(
        "catalog: catalog.yaml\ncaptures: [cap-a, cap-b, cap-c, cap-d]\nworkdir: work\nstages:\n"
        "  step:\n    plugin: fault-wait\n    inputs: {lf: source}\n"
        f"    per_capture: {{cap-b: {{started: '{started}', release: '{release}'}}}}\n"
        "  mean:\n    plugin: toy-mean\n    inputs: {lf: step}\n")
    return path


def _run(pipeline: Path, workdir: Path, *extra: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lfgraph", "run", str(pipeline), "--no-progress",
                           "--workdir", str(workdir), *extra], capture_output=True, text=True,
                          timeout=300, **kw)


def _assert_same_stores(a: Path, b: Path) -> None:
    for cap in CAPTURES:
        for node in NODES:
            sa, sb = a / cap / f"{node}.zarr", b / cap / f"{node}.zarr"
            chunks_a = {p.relative_to(sa): p.read_bytes() for p in sa.rglob("*") if _is_chunk(p)}
            chunks_b = {p.relative_to(sb): p.read_bytes() for p in sb.rglob("*") if _is_chunk(p)}
            assert chunks_a, f"{cap}/{node}: no chunk files"
            assert chunks_a == chunks_b, f"{cap}/{node}: chunk files differ"
            da, db = xr.open_zarr(sa), xr.open_zarr(sb)
            assert set(da.variables) == set(db.variables)
            for var in da.variables:
                np.testing.assert_array_equal(da[var].values, db[var].values)


def _is_chunk(p: Path) -> bool:
    """Data chunks; metadata (provenance: seconds, paths) and the ownership manifest differ by run."""
    return p.is_file() and p.name != "zarr.json" and not p.name.startswith(".")


def _leftovers(work: Path) -> list[str]:
    return sorted(str(p.relative_to(work)) for p in work.rglob(".*")
                  if ".tmp~" in p.name or ".old~" in p.name or "pending" in p.name)


@pytest.fixture
def kill_project(toy_project, fault_plugin, tmp_path):
    started, release = tmp_path / "started", tmp_path / "release"
    started.mkdir()
    pipeline = _pipeline(toy_project, started, release)
    return toy_project, pipeline, started, release


def _reference(kill_project, tmp_path: Path) -> Path:
    """The uninterrupted threads run (in this process: no start-up cost); its start markers are
    removed and the release taken back, for the run under test."""
    from lfgraph.cli import main

    _, pipeline, started, release = kill_project
    release.touch()
    ref = tmp_path / "reference"
    assert main(["run", str(pipeline), "--no-progress", "--workdir", str(ref), "--scheduler", "threads"]) == 0
    release.unlink()
    for f in started.iterdir():
        f.unlink()
    return ref


def test_a_worker_sigkilled_mid_stage_on_an_external_scheduler(kill_project, tmp_path):
    proj, pipeline, started, release = kill_project
    ref = _reference(kill_project, tmp_path)
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "3"}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        _wait_for(lambda: sched_file.is_file() and sched_file.stat().st_size > 0, "the scheduler file")
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [subprocess.Popen([sys.executable, "-m", "dask", "worker", "--scheduler-file", str(sched_file),
                                     "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                                     "--name", f"w{i}"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
                   for i in range(2)]
        procs += workers
        run = subprocess.Popen([sys.executable, "-m", "lfgraph", "run", str(pipeline), "--no-progress",
                                "--workdir", str(tmp_path / "cluster"), "--scheduler", address],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=proj, env=env)
        procs.append(run)
        marker = started / "cap-b.started"
        _wait_for(lambda: marker.is_file() or run.poll() is not None, "cap-b's stage to start on a worker")
        assert run.poll() is None, run.communicate()
        victim = int(marker.read_text())
        assert victim in {w.pid for w in workers}, "the stage runs in a worker process"
        os.kill(victim, signal.SIGKILL)  # in the middle of the stage
        marker.unlink()
        release.touch()  # the retry on the surviving worker may finish
        out, err = run.communicate(timeout=300)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)
    assert run.returncode == 0, out + err
    # results the dead worker held are recomputed (as reuses of the stores it had written)
    assert re.search(r"(\d+) computed, (\d+) reused, 0 failed, 0 skipped; 4/4 captures ok", out), out
    computed, reused = map(int, re.search(r"(\d+) computed, (\d+) reused", out).groups())
    assert computed + reused == 12 and computed >= 9, out  # every node but dead-worker reuses ran once
    assert "RETRIED cap-b/step: its dask worker died 1× while it held the task; recomputed on tcp://127.0.0.1:" in out
    _assert_same_stores(tmp_path / "cluster", ref)
    assert _leftovers(tmp_path / "cluster") == []


def test_lfgraph_run_sigkilled_mid_stage_then_rerun_matches_an_uninterrupted_run(kill_project, tmp_path):
    proj, pipeline, started, release = kill_project
    ref = _reference(kill_project, tmp_path)
    work = tmp_path / "killed"
    run = subprocess.Popen([sys.executable, "-m", "lfgraph", "run", str(pipeline), "--no-progress",
                            "--workdir", str(work), "--scheduler", "threads"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=proj)
    try:
        _wait_for(lambda: (started / "cap-b.started").is_file() or run.poll() is not None, "cap-b's stage")
        assert run.poll() is None, run.communicate()
        run.send_signal(signal.SIGKILL)
        run.wait(timeout=30)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == -signal.SIGKILL
    assert not (work / "cap-b" / "step.zarr").exists(), "nothing of the killed stage is complete"
    release.touch()
    again = _run(pipeline, work, "--scheduler", "threads", cwd=proj)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "0 failed, 0 skipped; 4/4 captures ok" in again.stdout
    _assert_same_stores(work, ref)
    assert _leftovers(work) == []
