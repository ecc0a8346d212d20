"""Two real ``lfgraph run`` processes on one workdir (a folder, or an S3 prefix on moto's server);
leftovers judged by locks, not PIDs.

Synchronisation is by events (files the stage drops, the waiting line on stderr); deadlines
only bound a hang. The truth: how many times the stage ran (it logs each run), exit codes and
the stores' checksums.
"""

import queue
import re
import shutil
import subprocess
import sys
import threading
import time

import pytest

from lfgraph.store import replace as store_mod
from lfgraph.store.integrity import check_store
from lfgraph.store.ownership import write_marker
from lfgraph.store.replace import recover_stale

DEADLINE = 90.0


def _wait_for(predicate, what):
    deadline = time.monotonic() + DEADLINE  # bounds a hang only
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def _lfgraph_run(proj, *extra):
    return subprocess.Popen([sys.executable, "-m", "lfgraph", "run", str(proj / "pipeline.yaml"), "--no-progress",
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=proj)


def _counts(summary: str) -> dict[str, int]:
    """The run summary's ``N computed, N reused, N failed`` counts."""
    found = re.search(r"(\d+) computed, (\d+) reused, (\d+) failed", summary)
    assert found, summary
    return dict(zip(("computed", "reused", "failed"), map(int, found.groups())))


def _lines(stream, sink: queue.Queue, keep: list):
    for line in stream:
        keep.append(line)
        sink.put(line)


def _two_runs(proj, *flags):
    """A first run held at its gate, a second one started then; the gate released once the second
    says it waits. Returns both runs' stdout and stderr and the second's waiting line."""
    events = proj / "events"
    first = _lfgraph_run(proj, *flags)
    second = None
    try:
        _wait_for(lambda: (events / "started").exists() or first.poll() is not None, "the first run's gate")
        assert first.poll() is None, first.communicate()
        second = _lfgraph_run(proj, *flags)
        said, err_lines = queue.Queue(), []
        reader = threading.Thread(target=_lines, args=(second.stderr, said, err_lines), daemon=True)
        reader.start()
        deadline = time.monotonic() + DEADLINE
        while True:  # the second run says it waits for a node the first one is writing
            line = said.get(timeout=max(deadline - time.monotonic(), 0.1))
            if "waiting for another lfgraph run writing" in line:
                break
        (events / "release").touch()
        out1, err1 = first.communicate(timeout=DEADLINE)
        out2 = second.stdout.read()
        second.wait(timeout=DEADLINE)
        reader.join(timeout=DEADLINE)
    finally:
        for proc in (first, second):
            if proc is not None and proc.poll() is None:
                proc.kill()
    err2 = "".join(err_lines)
    assert first.returncode == 0, out1 + err1
    assert second.returncode == 0, out2 + err2
    assert (events / "log").read_text().count("cap-a") == 1, "the gate ran once: no store written twice"
    return out1, out2, line


def _computed_once(out1: str, out2: str, force: bool) -> None:
    """The first run computed source and gate; the second reused the gate (with --force it also
    recomputes the source, which the first run wrote before the second started). Once the gate
    is released, either run may reach `mean` first: whichever does computes it, the other waits
    and reuses it, so `mean` is computed exactly once between them."""
    first_counts, second_counts = _counts(out1), _counts(out2)
    assert first_counts["failed"] == second_counts["failed"] == 0, out1 + out2
    assert first_counts["computed"] in (2, 3), out1
    assert second_counts["computed"] == (1 if force else 0) + (3 - first_counts["computed"]), out2
    assert first_counts["computed"] + first_counts["reused"] == 3, out1
    assert second_counts["computed"] + second_counts["reused"] == 3, out2


@pytest.mark.parametrize("force", [False, True], ids=["plain", "--force"])
def test_a_second_run_waits_for_the_first_and_reuses_its_result(gate_project, force):
    out1, out2, line = _two_runs(gate_project, *(["--force"] if force else []))
    assert "cap-a/" in line and str(gate_project / "work" / "cap-a") in line
    _computed_once(out1, out2, force)
    for node in ("source", "gate", "mean"):
        check_store(gate_project / "work" / "cap-a" / f"{node}.zarr", chunks=True)
    leftovers = [p.name for p in (gate_project / "work").rglob(".*") if "~" in p.name]
    assert not leftovers


def test_two_runs_on_one_s3_prefix_wait_through_the_lease_and_compute_once(gate_project, s3):
    """On S3 the node's lease (a conditional-write object) does what the lock file does on disk."""
    import json

    import numpy as np
    import xarray as xr
    from zarr.storage import FsspecStore

    from lfgraph.store.objectfs import RemoteLocation
    from lfgraph.store.remote import check_remote_store

    client, bucket = s3
    url = f"s3://{bucket}/w"
    out1, out2, line = _two_runs(gate_project, "--workdir", url)
    assert f"cap-a/gate: waiting for another lfgraph run writing {url}/cap-a/gate.zarr" in line
    _computed_once(out1, out2, False)
    src = xr.open_zarr(FsspecStore.from_url(f"{url}/cap-a/source.zarr", read_only=True))
    gate = xr.open_zarr(FsspecStore.from_url(f"{url}/cap-a/gate.zarr", read_only=True))
    np.testing.assert_array_equal(gate["lf"].values, src["lf"].values * np.float32(2.0))  # the gate's own rule
    for node in ("source", "gate", "mean"):
        check_remote_store(RemoteLocation(f"{url}/cap-a/{node}.zarr"), chunks=True)
        lease = json.loads(client.get_object(Bucket=bucket, Key=f"w/cap-a/.{node}.zarr.lease")["Body"].read())
        assert lease["state"] == "released"
    assert not (gate_project / "work").exists()


HOLDER = """
import sys
from pathlib import Path
from lfgraph.core.locks import writing
with writing(Path(sys.argv[1])):
    print("held", flush=True)
    sys.stdin.read()
"""


def _leftover(path, pid):
    tmp = path.with_name(f".{path.name}.tmp~{store_mod.HOST}~{pid}~0badc0de")
    tmp.mkdir(parents=True)
    write_marker(tmp, "store", state="writing")
    (tmp / "zarr.json").write_text("{}")
    return tmp


def test_a_pid_1_writers_leftovers_are_tidied(tmp_path):
    """PID 1 is alive in every container (and is lfgraph itself after a restart)."""
    path = tmp_path / "cap" / "node.zarr"
    tmp = _leftover(path, 1)
    recover_stale(path)
    assert not tmp.exists(), "no live writer holds the node's lock: the leftover is stale"


def test_a_live_writers_temporaries_are_left_alone_until_it_lets_go(tmp_path):
    path = tmp_path / "cap" / "node.zarr"
    tmp = _leftover(path, 1)
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(path)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        recover_stale(path)
        assert tmp.exists(), "a writer holding the node's lock is alive: its temporary stays"
    finally:
        holder.communicate("", timeout=60)
    recover_stale(path)
    assert not tmp.exists()


def test_only_lfgraphs_own_temporaries_are_tidied(tmp_path):
    path = tmp_path / "cap" / "node.zarr"
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()  # a writer pid that no longer exists: the name alone would call it stale
    alien = path.with_name(f".{path.name}.tmp~{store_mod.HOST}~{gone.pid}~0000abcd")
    alien.mkdir(parents=True)
    (alien / "thesis.tex").write_text("not lfgraph's")
    recover_stale(path)
    assert (alien / "thesis.tex").read_text() == "not lfgraph's"
    shutil.rmtree(alien)
