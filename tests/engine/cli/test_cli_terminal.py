"""The real ``lfgraph`` command in a subprocess: the progress bar on a terminal, and --help."""

import os
import pty
import re
import subprocess
import sys
import time

import pytest

from lfgraph.cli import main

BAR = re.compile(r"\[#* *\] \d+/12 +\d+%")  # lfgraph.core.progress status line: [###   ] 3/12  25%
CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f]")  # anything but newline


def _run_in_pty(argv, *, cwd, timeout=60.0):
    """Run ``argv`` with stdin/stdout/stderr on a pseudo-terminal; return (exit code, output)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, cwd=cwd, stdin=slave, stdout=slave, stderr=slave, close_fds=True)
    os.close(slave)
    chunks, deadline = [], time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: every holder of the terminal's other end is gone
                break
            if not data:
                break
            chunks.append(data)
        code = proc.wait(timeout=max(deadline - time.monotonic(), 1.0))
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    return code, b"".join(chunks).decode("utf-8", "replace")


def test_progress_bar_on_a_terminal_and_not_on_a_pipe(toy_project, toy_only):
    pipeline = str(toy_project / "pipeline.yaml")
    code, out = _run_in_pty([sys.executable, "-m", "lfgraph", "run", pipeline], cwd=toy_project)
    assert code == 0, out
    assert BAR.search(out), out  # the status line, redrawn on the terminal
    assert "12 computed, 0 reused, 0 failed" in out
    # erased before the results: the last status line leaves nothing on screen
    assert not BAR.search(out.rsplit("\r\x1b[K", 1)[1]), out

    # the same command with stdout / stderr on pipes: a log, no bar (and a clean summary)
    proc = subprocess.run([sys.executable, "-m", "lfgraph", "run", pipeline, "--force"],
                          cwd=toy_project, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert not BAR.search(proc.stdout) and not BAR.search(proc.stderr)
    assert not CONTROL.search(proc.stderr), repr(proc.stderr)  # plain lines, no \r or escapes
    assert "lfgraph: [12/12] " in proc.stderr
    assert "12 computed, 0 reused, 0 failed" in proc.stdout


DESCRIBES = {
    None: "Light-field batch engine",
    "run": "one Dask graph over all selected captures",
    "validate": "without running anything",
    "plugins": "entry-point group 'lfgraph'",
    "catalog": "List the captures of CATALOG",
    "inspect": "Describe an lfgraph zarr store",
}


@pytest.mark.parametrize("command", list(DESCRIBES), ids=lambda c: c or "lfgraph")
def test_help_of_every_command_exits_0_and_describes_it(command, capsys):
    argv = ([command] if command else []) + ["--help"]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: lfgraph{' ' + command if command else ''}")
    assert DESCRIBES[command] in out
    assert "exit codes:" in out
    if command is None:
        for sub in ("run", "validate", "plugins", "catalog", "inspect"):
            assert f"    {sub} " in out, f"{sub} missing from the command list"


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "p.yaml", "--workers", "0"])
    assert info.value.code == 2
    assert "--workers: must be at least 1" in capsys.readouterr().err
    assert main([]) == 2


def test_unknown_scheduler_is_a_usage_error_not_a_traceback(toy_project, capsys):
    assert main(["run", str(toy_project / "pipeline.yaml"), "--scheduler", "gpu"]) == 2
    err = capsys.readouterr().err
    assert "error: --scheduler: unknown scheduler 'gpu'" in err and "Traceback" not in err
    assert not (toy_project / "work").exists()
