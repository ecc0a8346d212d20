"""Skips that cannot hide a failure: shared data, importorskip, and the CI command."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from lfgraph.testing import REQUIRE_ENV, SHARED_DATA_ENV, shared_data

ROOT = Path(__file__).resolve().parents[2]


def test_missing_shared_data_skips_locally_and_fails_when_required(tmp_path, monkeypatch):
    monkeypatch.setenv(SHARED_DATA_ENV, str(tmp_path))
    (tmp_path / "present").mkdir()
    assert shared_data("present") == tmp_path / "present"
    monkeypatch.delenv(REQUIRE_ENV, raising=False)
    with pytest.raises(pytest.skip.Exception, match=r"shared data not found: .*renamed_set"):
        shared_data("renamed_set", "a.png")
    monkeypatch.setenv(REQUIRE_ENV, "1")
    with pytest.raises(pytest.fail.Exception, match=rf"shared data not found: .*renamed_set/a\.png.*{REQUIRE_ENV}=1"):
        shared_data("renamed_set", "a.png")


def _requirement_names(specs) -> set[str]:
    return {re.split(r"[<>=!~\[; ]", s, maxsplit=1)[0].lower().replace("_", "-") for s in specs}


def test_importorskip_only_for_packages_the_project_does_not_require():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    required = _requirement_names(project["dependencies"]) | _requirement_names(
        project.get("optional-dependencies", {}).get("test", []))
    own = {"lfgraph", "lfgraph_plugins"}
    found = {}
    for path in (ROOT / "tests").rglob("*.py"):
        for name in re.findall(r"importorskip\(\s*f?[\"']([^\"']+)[\"']", path.read_text()):
            found.setdefault(name, []).append(path.relative_to(ROOT).as_posix())
    for name, where in found.items():
        top = name.split(".")[0]
        assert top not in own, f"importorskip of the project's own module {name!r} in {where}: import it"
        assert top.lower().replace("_", "-") not in required, f"importorskip of required {name!r} in {where}"


def test_ci_runs_the_readme_test_command_with_skip_reasons_and_required_data():
    ci = (ROOT / ".ci" / "run").read_text()
    readme = (ROOT / "README.md").read_text()
    command = re.search(r"^pip install -e \"\.\[test\]\" && python -m pytest[^\n]*$", readme, re.M)
    assert command, "the README's test command"
    assert command.group(0) in ci.splitlines(), "CI runs exactly the README's test command"
    assert " -rs" in command.group(0)
    assert f"export {REQUIRE_ENV}=1" in ci
