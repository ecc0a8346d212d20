"""Progress: names stage and capture, moves during a long stage, plain lines off a terminal,
no debris on one; --version, --dashboard and --performance-report."""

import io
import re
import subprocess
import sys
import threading

import pytest

from lfgraph.core import progress
from lfgraph.cli import main

from test_cli_terminal import _run_in_pty

CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f]")  # anything but newline

STEPS_PLUGIN = '''
import time

import numpy as np
import xarray as xr

from lfgraph import Params, Stage, hookimpl, progress


class StepsParams(Params):
    steps: int = 4
    pause: float = 0.0


class Steps(Stage):
    id = "toy-steps"
    description = "a long stage that reports each of its steps"
    Params = StepsParams
    inputs = ("lf",)

    def run(self, inputs, params, ctx):
        for i in range(params.steps):
            time.sleep(params.pause)
            progress.report(i + 1, params.steps, what="step")
        return xr.Dataset({"n": ("k", np.array([params.steps]))})


@hookimpl
def lfgraph_register_stages(register):
    register(Steps)
'''

PIPELINE = """\
catalog: catalog.yaml
captures: [cap-a, cap-b]
workdir: work
stages:
  slow:
    plugin: toy-steps
    inputs: {lf: source}
    params: {steps: 4, pause: 0.3}
"""


@pytest.fixture
def steps_project(toy_project, toy_only, install_plugin, monkeypatch):
    install_plugin("stepsplug", {"steps": "stepsplug"}, {"stepsplug": STEPS_PLUGIN})
    # toy_only disabled every other entry point when it ran; the new one stays enabled
    (toy_project / "steps.yaml").write_text(PIPELINE)
    return toy_project / "steps.yaml"


def test_plain_lines_per_step_and_per_task():
    out = io.StringIO()
    with progress.Progress(2, out=out, terminal=False, interval=0.0) as board:
        with progress.task("cap-a", "slow"):
            for i in range(2):
                progress.report(i + 1, 2, what="step")
        board.finish(("cap-a", "slow"), "computed", 1.5)
        progress.report(1, 1)  # outside any task: ignored
        board.finish(("cap-b", "slow"), "reused", 0.01)
    assert out.getvalue().splitlines() == [
        "lfgraph: slow cap-a: 50% step 1/2",
        "lfgraph: slow cap-a: 100% step 2/2",
        "lfgraph: [1/2] slow cap-a: computed 1.50s",
        "lfgraph: [2/2] slow cap-b: reused 0.01s",
    ]
    progress.report(1, 2)  # no run: a no-op, never an error


def test_report_from_a_stage_helper_thread_reaches_the_only_running_task():
    out = io.StringIO()
    with progress.Progress(1, out=out, terminal=False, interval=0.0):
        with progress.task("cap", "render"):
            t = threading.Thread(target=progress.report, args=(3, 4), kwargs={"what": "band"})
            t.start()
            t.join()
    assert out.getvalue() == "lfgraph: render cap: 75% band 3/4\n"


def test_status_line_names_running_tasks_and_fits_the_width():
    board = progress.Progress(4, out=io.StringIO(), terminal=False)
    board.begin(("cap-a", "decode"))
    board.advance(("cap-a", "decode"), 0.5, "view row 7/14")
    board.finish(("cap-b", "decode"))
    line = board.status_line(200)
    assert line.startswith("[#######             ] 1/4  38% | decode cap-a 50% (view row 7/14) | ")
    assert len(board.status_line(30)) <= 30


def test_terminal_bar_moves_during_a_long_stage_and_is_erased(steps_project, monkeypatch):
    monkeypatch.setenv("COLUMNS", "150")  # the terminal's width (the pty has none)
    code, out = _run_in_pty([sys.executable, "-m", "lfgraph", "run", str(steps_project)], cwd=steps_project.parent)
    assert code == 0, out
    for cap in ("cap-a", "cap-b"):
        for i in range(1, 5):  # every step shows: steps are 0.3 s apart, longer than the 0.2 s throttle
            assert re.search(rf"slow {cap} \d+% \(step {i}/4\)", out), (cap, i, out)
    tail = out.rsplit("\r\x1b[K", 1)[1]  # after the last erase: the summary alone
    assert "4 computed, 0 reused" in tail and not re.search(r"\] \d+/4", tail), repr(tail)
    assert re.search(r"\] [0-3]/4 .*\| slow cap-[ab] 50% \(step 2/4\)", out)
    assert max(len(s.removesuffix("\x1b[K")) for s in out.split("\r") if "\x1b[K" in s) < 150


def test_plain_lines_on_a_pipe_have_no_control_characters(steps_project):
    proc = subprocess.run([sys.executable, "-m", "lfgraph", "run", str(steps_project)], cwd=steps_project.parent,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert not CONTROL.search(proc.stderr), repr(proc.stderr)
    done = [re.fullmatch(r"lfgraph: \[(\d)/4\] (\S+) (\S+): (\w+) [\d.]+s", ln)
            for ln in proc.stderr.splitlines() if ln.startswith("lfgraph: [")]
    assert all(done), proc.stderr
    assert sorted(int(m[1]) for m in done) == [1, 2, 3, 4]
    assert sorted((m[2], m[3], m[4]) for m in done) == [
        ("slow", "cap-a", "computed"), ("slow", "cap-b", "computed"),
        ("source", "cap-a", "computed"), ("source", "cap-b", "computed")]


def test_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"lfgraph {version('lfgraph')}"


def test_dashboard_and_performance_report_need_a_distributed_run(toy_project, toy_only, capsys):
    pipeline = str(toy_project / "pipeline.yaml")
    assert main(["run", pipeline, "--scheduler", "threads", "--dashboard"]) == 2
    assert "--dashboard needs a dask.distributed run, not --scheduler threads" in capsys.readouterr().err
    missing = toy_project / "no-such-folder" / "report.html"
    assert main(["run", pipeline, "--performance-report", str(missing)]) == 2
    assert f"--performance-report: {missing.parent}: no such folder" in capsys.readouterr().err
    assert not (toy_project / "work").exists()  # nothing ran


def test_dashboard_address_and_performance_report_on_a_local_cluster(toy_project, toy_only, capsys):
    report = toy_project / "perf.html"
    code = main(["run", str(toy_project / "pipeline.yaml"), "--workers", "1", "--dashboard",
                 "--performance-report", str(report), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0, err
    link = re.search(r"^dashboard: (http://\S+/status)$", err, re.M)
    assert link, err
    html = report.read_text()
    assert "<html" in html.lower() and "Dask Performance Report" in html
    assert "toy" in html or "execute_node" in html  # the run's own tasks are in it
