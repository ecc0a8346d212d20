"""Benchmark: mutation testing (mutmut 3) of the kernels users rely on — how many plausible bugs the tests kill.

    python benchmarks/bench_mutation.py [--module NAME ...] [--sample N --seed S] [--workdir DIR]

With no ``--module`` every module of :data:`MODULES` runs in full (calibration, depth, panorama,
viewer page generation, chunk I/O and integrity, the Lytro reader). Per module the driver stages
a folder (``lfgraph/``, ``lfgraph_plugins/``, ``tests/`` and the repository files tests read, as
links), writes mutmut's ``[tool.mutmut]`` there (the module's files; its fast tests as the test
selection) and runs ``nice -n 15 python -m mutmut run --max-children 1``: one worker, each mutant
checked by the tests that executed the mutated function in the clean run. mutmut does not mutate
decorated functions, so the numba kernels (``@numba.njit``) stay outside; the table says so.

Printed and written: per module mutants, killed, survived, timeouts, other (no tests / suspicious
/ segfault), % killed; every survivor with file:line and the mutation, marked equivalent where
:mod:`mutation_equivalents` explains why no test can tell it apart. Raw logs go to
``benchmarks/results/bench_mutation-<module>-<date>-<commit>.txt`` and the page
``docs/benchmarks/bench_mutation.md`` is rewritten from every module's latest log
(``--no-page`` leaves it alone).

``--sample N`` checks a seeded random sample of N mutants per module (mutant names after
generation); the page then states the sample size beside the module's total.

Needs mutmut (``pip install -e '.[bench]'``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import random
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mutation_report  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results"
# what tests read beside the code (linked into the staged folder and copied into mutmut's mutants/)
ALSO = ("pipelines", "data-catalog.yaml", "calibration-catalog.yaml", "docs", "benchmarks", "README.md")


@dataclass(frozen=True)
class Module:
    """One module under mutation: the files mutated and the fast tests that check them."""

    files: tuple[str, ...]
    tests: tuple[str, ...]


MODULES: dict[str, Module] = {
    "viewer": Module(
        files=("lfgraph_plugins/viewer/page.py",),
        tests=("tests/plugins/viewer/test_page.py",  # and the deprecated keywords' test (not the browser's)
               "tests/plugins/viewer/test_viewer.py::test_write_viewer_flat_projection_keywords_still_work_with_a_deprecation_warning")),
    "store": Module(
        files=("lfgraph/store/chunkread.py", "lfgraph/store/chunkwrite.py", "lfgraph/store/integrity.py"),
        tests=("tests/engine/store/test_chunkread.py", "tests/engine/store/test_store_checks.py")),
    "panorama": Module(
        files=("lfgraph_plugins/panorama/cylinder.py", "lfgraph_plugins/panorama/yaw.py"),
        tests=("tests/plugins/panorama", "-k", "not vr_select")),
    "calibration": Module(
        files=tuple(f"lfgraph_plugins/calibration/{n}.py" for n in (
            "corners", "zhang", "fov", "keyparams", "depth", "depth_evidence", "evidence", "lftoolbox_poses")),
        tests=("tests/plugins/calibration",)),
    "depth": Module(
        files=tuple(f"lfgraph_plugins/depth/{n}.py" for n in (
            "aggregate", "colormap", "confidence", "cost_volume", "estimate", "focus", "layers", "regularise",
            "settings")),
        tests=("tests/plugins/depth",)),
    "lytro": Module(
        files=tuple(f"lfgraph_plugins/lytro/{n}.py" for n in (
            "container", "sections", "illum_metadata", "raw", "bitpack")),
        tests=("tests/plugins/lytro", "-k", "not imageio_decodes_a_full_size")),
}


def _source(rel: str) -> Path:
    """Where a staged path lives in the repository (``lfgraph_plugins/`` is under ``plugins/``)."""
    return REPO / "plugins" / rel if rel.startswith("lfgraph_plugins") else REPO / rel


def stage(workdir: Path, module: Module) -> None:
    """Lay out ``workdir`` for mutmut: links to the code, tests and data files, and its config."""
    workdir.mkdir(parents=True, exist_ok=True)
    for name in ("lfgraph", "lfgraph_plugins", "tests", *ALSO):
        link = workdir / name
        if not link.is_symlink():
            link.symlink_to(_source(name))
    toml = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    cfg = {"source_paths": ["lfgraph", "lfgraph_plugins"], "only_mutate": list(module.files),
           "also_copy": list(ALSO), "pytest_add_cli_args": ["-q", "-x", "--tb=line", "-p", "no:warnings", "-p", "no:xvfb"],
           "pytest_add_cli_args_test_selection": list(module.tests), "use_git_change_detection": False,
           # wall-clock limit per mutant: (tests' clean time + 3 s) × 40 — the machine is shared and niced
           "timeout_multiplier": 40.0, "timeout_constant": 3.0,
           # each mutant's tests in a process forked from a server that never ran a kernel: numba's
           # threading layer does not survive a fork of a process that used it (mutants died of SIGTERM)
           "process_isolation": "forkserver"}
    body = "\n".join(f"{k} = {json.dumps(v)}" for k, v in cfg.items())
    (workdir / "pyproject.toml").write_text(toml + "\n[tool.mutmut]\n" + body + "\n", encoding="utf-8")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # mutmut puts its mutants/ first; the repository's own code must not shadow it
    extra = os.environ.get("LFGRAPH_MUTMUT_PATH")  # a folder mutmut was installed into with pip --target
    if extra:
        env["PYTHONPATH"] = extra
    env.setdefault("LFGRAPH_SHARED_DATA", str(REPO.parent / "shared" / "data"))
    env["NUMBA_CACHE_DIR"] = str(Path(env.get("TMPDIR", "/tmp")) / "lfgraph-mutation-numba")
    return env


def mutant_names(workdir: Path) -> list[str]:
    """Every mutant mutmut generated (read from its ``.meta`` files)."""
    names = []
    for meta in sorted((workdir / "mutants").rglob("*.py.meta")):
        names += json.loads(meta.read_text())["exit_code_by_key"]
    return names


def run_module(name: str, workdir: Path, sample: int | None, seed: int) -> dict:
    """Run mutmut on one module in ``workdir``; return the parsed results."""
    module = MODULES[name]
    stage(workdir, module)
    cmd = ["nice", "-n", "15", sys.executable, "-m", "mutmut", "run", "--max-children", "1"]
    log = []
    sampled, population = None, None
    if sample:
        # generate the mutants only, then check a seeded sample
        log.append(mutation_report.generate(workdir, _env()))
        names = mutant_names(workdir)
        population = len(names)
        sampled = sorted(random.Random(seed).sample(names, min(sample, len(names))))
        cmd += sampled
    proc = subprocess.run(cmd, cwd=workdir, env=_env(), capture_output=True, text=True)
    log.append(proc.stdout + proc.stderr)
    results = mutation_report.collect(workdir, module.files, env=_env(), only=sampled)
    results.update(module=name, files=list(module.files), tests=list(module.tests), sample=sample, seed=seed,
                   population=population,
                   exit_code=proc.returncode, log="\n".join(log))
    return results


def _commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True)
    return out.stdout.strip() or "unknown"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--module", action="append", choices=sorted(MODULES), help="default: all")
    ap.add_argument("--sample", type=int, help="check a seeded random sample of N mutants per module")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workdir", type=Path, default=Path(os.environ.get("TMPDIR", "/tmp")) / "lfgraph-mutation")
    ap.add_argument("--no-page", action="store_true", help="do not rewrite docs/benchmarks/bench_mutation.md")
    args = ap.parse_args(argv)
    try:
        subprocess.run([sys.executable, "-c", "import mutmut"], env=_env(), check=True, capture_output=True)
    except subprocess.CalledProcessError:
        print("mutmut is not importable: pip install -e '.[bench]'", file=sys.stderr)
        return 2
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    date, commit = dt.date.today().isoformat(), _commit()
    RESULTS.mkdir(parents=True, exist_ok=True)
    failed = False
    for name in args.module or list(MODULES):
        res = run_module(name, args.workdir / name, args.sample, args.seed)
        res.update(date=date, commit=commit, uptime=uptime, stamp=dt.datetime.now(dt.timezone.utc).isoformat(),
                   load_after=subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
        stem = f"bench_mutation-{name}-{date}-{commit}"
        if res["exit_code"] != 0:  # no figures from a run mutmut did not finish
            print(f"{name}: mutmut exited {res['exit_code']}; its output:\n{res['log'][-3000:]}", file=sys.stderr)
            failed = True
            continue
        (RESULTS / f"{stem}.txt").write_text(mutation_report.log_text(res), encoding="utf-8")
        (RESULTS / f"{stem}.json").write_text(json.dumps({k: v for k, v in res.items() if k != "log"}, indent=1),
                                               encoding="utf-8")
        print(mutation_report.summary_line(res), flush=True)
    if not args.no_page:
        page = REPO / "docs" / "benchmarks" / "bench_mutation.md"
        page.write_text(mutation_report.page(RESULTS, MODULES), encoding="utf-8")
        print(f"wrote {page.relative_to(REPO)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
