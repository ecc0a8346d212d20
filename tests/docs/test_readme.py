"""The README stays a short front page whose links all lead somewhere (the site checks its own)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_the_readme_is_short_and_keeps_both_quickstart_commands():
    assert len(README.splitlines()) <= 200, "measurements and details go to docs/, not the README"
    assert "python3 -m venv .venv && . .venv/bin/activate && pip install -e . && lfgraph run pipelines/demo.yaml" in README
    assert '\npip install -e ".[test]" && python -m pytest -q -rs\n' in README


def test_every_relative_link_and_image_of_the_readme_exists():
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README)
    local = [t for t in targets if "://" not in t]
    assert local, "the README links the docs"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README links to missing files: {missing}"
