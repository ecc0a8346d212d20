"""Two real ``lfgraph run`` processes on one workdir; leftovers judged by locks, not PIDs.

Synchronisation is by events (files the stage drops, the waiting line on stderr); deadlines
only bound a hang. The truth: how many times the stage ran (it logs each run), exit codes and
the stores' checksums.
"""

import os
import queue
import re
import shutil
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from lfgraph.store import replace as store_mod
from lfgraph.store.integrity import check_store
from lfgraph.store.ownership import write_marker
from lfgraph.store.replace import recover_stale

GATE_PLUGIN = textwrap.dedent('''
    import os
    import time
    from pathlib import Path

    import numpy as np

    from lfgraph import Params, Stage, hookimpl


    class GateParams(Params):
        started: str
        release: str
        log: str


    class Gate(Stage):
        id = "toy-gate"
        version = "1"
        description = "log a run, say it started, wait to be released, double the light field"
        Params = GateParams
        inputs = ("lf",)

        def run(self, inputs, params, ctx):
            with open(params.log, "a") as f:
                f.write(f"{ctx.capture} {os.getpid()}\\n")
            Path(params.started).touch()
            deadline = time.monotonic() + 90  # bounds a hang only
            while not os.path.exists(params.release):
                if time.monotonic() > deadline:
                    raise TimeoutError("the test never released the gate")
                time.sleep(0.01)
            ds = inputs["lf"].copy()
            ds["lf"] = ds["lf"] * np.float32(2.0)
            return ds


    @hookimpl
    def lfgraph_register_stages(register):
        register(Gate)
''')

DEADLINE = 90.0


def _wait_for(predicate, what):
    deadline = time.monotonic() + DEADLINE  # bounds a hang only
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


@pytest.fixture
def gate_project(toy_project, install_plugin, toy_only):
    install_plugin("gateplug", {"gate": "gateplug"}, {"gateplug": GATE_PLUGIN})
    events = toy_project / "events"
    events.mkdir()
    (toy_project / "pipeline.yaml").write_text(f"""\
catalog: catalog.yaml
sources: [cap-a]
workdir: work
stages:
  gate:
    plugin: toy-gate
    inputs: {{lf: source}}
    params: {{started: '{events / "started"}', release: '{events / "release"}', log: '{events / "log"}'}}
  mean:
    plugin: toy-mean
    inputs: {{lf: gate}}
""")
    return toy_project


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


@pytest.mark.parametrize("force", [False, True], ids=["plain", "--force"])
def test_a_second_run_waits_for_the_first_and_reuses_its_result(gate_project, force):
    events = gate_project / "events"
    flags = ["--force"] if force else []
    first = _lfgraph_run(gate_project, *flags)
    second = None
    try:
        _wait_for(lambda: (events / "started").exists() or first.poll() is not None, "the first run's gate")
        assert first.poll() is None, first.communicate()
        second = _lfgraph_run(gate_project, *flags)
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
    assert "cap-a/" in line and str(gate_project / "work" / "cap-a") in line
    assert (events / "log").read_text().count("cap-a") == 1, "the gate ran once: no store written twice"
    # The first run computed source and gate; the second reused the gate (with --force it also
    # recomputes the source, which the first run wrote before the second started). Once the gate
    # is released, either run may reach `mean` first: whichever does computes it, the other
    # waits and reuses it, so `mean` is computed exactly once between them.
    first_counts, second_counts = _counts(out1), _counts(out2)
    assert first_counts["failed"] == second_counts["failed"] == 0, out1 + out2
    assert first_counts["computed"] in (2, 3), out1
    assert second_counts["computed"] == (1 if force else 0) + (3 - first_counts["computed"]), out2
    assert first_counts["computed"] + first_counts["reused"] == 3, out1
    assert second_counts["computed"] + second_counts["reused"] == 3, out2
    for node in ("source", "gate", "mean"):
        check_store(gate_project / "work" / "cap-a" / f"{node}.zarr", chunks=True)
    leftovers = [p.name for p in (gate_project / "work").rglob(".*") if "~" in p.name]
    assert not leftovers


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
