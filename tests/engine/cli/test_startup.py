"""Start-up: listing plugins and validating a pipeline import no numerical kernel.

A property of the import graph, not a timing: each command runs in a fresh interpreter and the
test reads that interpreter's ``sys.modules`` afterwards. The heavy packages load only when a
stage runs (``benchmarks/bench_startup.py`` measures what that buys).
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
HEAVY = ["numba", "cv2", "scipy", "skimage", "distributed", "matplotlib"]

PROBE = """
import contextlib, io, json, sys
from lfgraph.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main(sys.argv[1:])
print(json.dumps({"code": code, "loaded": [m for m in %r if m in sys.modules]}))
""" % (HEAVY,)


def _loaded_after(*argv: str) -> dict:
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [("plugins",), ("plugins", "--params"), ("validate", "pipelines/demo.yaml")],
                         ids=" ".join)
def test_no_kernel_imported_before_a_stage_runs(argv):
    out = _loaded_after(*argv)
    assert out["code"] == 0
    assert out["loaded"] == [], f"lfgraph {' '.join(argv)} imported {out['loaded']}"


def test_a_stage_still_finds_its_kernels_when_it_runs(tmp_path):
    # The deferred imports are real: running the focal-stack stage loads numba.
    probe = (
        "import sys, numpy as np\n"
        "from lfgraph.model import make_light_field\n"
        "from lfgraph.plugins.stage import StageContext\n"
        "from lfgraph_plugins.refocus.stage import FocalStack\n"
        "assert 'numba' not in sys.modules\n"
        "ds = make_light_field(np.ones((3, 3, 4, 5, 1), np.float32))\n"
        "st = FocalStack()\n"
        "out = st.run({'lf': ds}, st.Params(alpha=[0.0]), StageContext(capture='c', node='n'))\n"
        "assert 'numba' in sys.modules\n"
        "print(float(out['focal_stack'].values.mean()))\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout.strip()) == pytest.approx(1.0)
