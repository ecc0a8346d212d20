"""The plugin tutorial's code is real: its package is installed as a distribution and its own
tests are run as a newcomer following ``docs/tutorial.md`` would run them."""

import subprocess
import sys
import tomllib
from pathlib import Path

TUTORIAL = Path(__file__).resolve().parents[2] / "docs" / "tutorial" / "lfgraph-mosaic"


def install_as_distribution(site: Path) -> None:
    """What ``pip install -e docs/tutorial/lfgraph-mosaic`` leaves: metadata with the entry point."""
    info = site / "lfgraph_mosaic-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: lfgraph-mosaic\nVersion: 0.1.0\n")
    project = tomllib.loads(TUTORIAL.joinpath("pyproject.toml").read_text())["project"]
    eps = "".join(f"{name} = {value}\n" for name, value in project["entry-points"]["lfgraph"].items())
    (info / "entry_points.txt").write_text("[lfgraph]\n" + eps)


def test_the_tutorial_plugin_passes_its_own_tests(tmp_path):
    site = tmp_path / "site"
    install_as_distribution(site)
    env_path = ":".join([str(site), str(TUTORIAL), *sys.path])
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "tests"], cwd=TUTORIAL,
                          capture_output=True, text=True, env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stdout + done.stderr
    assert "6 passed" in done.stdout, done.stdout
