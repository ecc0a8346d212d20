"""Reading mutmut's results for :mod:`bench_mutation`: statuses, the survivors' diffs, the page.

mutmut keeps one ``mutants/<file>.meta`` JSON per mutated file (``exit_code_by_key``: mutant name
→ exit code of its test run); a survivor's diff comes from mutmut's own ``get_diff_for_mutant``
run in the staged folder. Survivors whose mutation :data:`mutation_equivalents.EQUIVALENT`
explains are reported as equivalent, with the reason.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mutation_equivalents

# mutmut's exit codes (mutmut.stats.status_by_exit_code, 3.8)
KILLED, SURVIVED, TIMEOUT = {1, 3}, {0}, {36, -24, 24, 152, 255}

_DIFFS = """
import json, sys
from mutmut.mutation.diff_apply import get_diff_for_mutant
out = {}
for name, path in json.loads(sys.stdin.read()):
    out[name] = get_diff_for_mutant(name, path=path)
print(json.dumps(out))
"""

_GENERATE = """
import mutmut.__main__ as m
from mutmut.utils.file_utils import copy_src_dir, copy_also_copy_files, setup_source_paths
from pathlib import Path
Path("mutants").mkdir(exist_ok=True)
copy_src_dir(); copy_also_copy_files(); setup_source_paths()
m.store_lines_covered_by_tests(); m.create_mutants(1)
"""


def generate(workdir: Path, env: dict) -> str:
    """Generate the mutants in ``workdir`` without running any test; return mutmut's output."""
    proc = subprocess.run([sys.executable, "-c", _GENERATE], cwd=workdir, env=env, capture_output=True, text=True)
    return proc.stdout + proc.stderr


def _status(code) -> str:
    if code in KILLED:
        return "killed"
    if code in SURVIVED:
        return "survived"
    if code in TIMEOUT:
        return "timeout"
    return {None: "not checked", 33: "no tests", 5: "no tests"}.get(code, f"other ({code})")


def _line_of(source: list[str], function: str, removed: str) -> int | None:
    """1-based line of ``removed`` (a line of the original function) in the file, searched after its ``def``."""
    start = next((i for i, s in enumerate(source) if s.lstrip().startswith(f"def {function}(")), 0)
    for i in range(start, len(source)):
        if source[i].strip() == removed.strip():
            return i + 1
    return None


def _describe(diff: str) -> tuple[str, str]:
    """The first changed line pair of a unified diff: (original, mutated)."""
    minus = [ln[1:] for ln in diff.splitlines() if ln.startswith("-") and not ln.startswith("---")]
    plus = [ln[1:] for ln in diff.splitlines() if ln.startswith("+") and not ln.startswith("+++")]
    return (minus[0] if minus else ""), (plus[0] if plus else "")


def _function(name: str) -> str:
    """The original function (or method) name in a mutmut mutant name."""
    base = name.partition("__mutmut_")[0].rpartition(".")[2]
    return base.rpartition("ǁ")[2] if "ǁ" in base else base.removeprefix("x_")


def collect(workdir: Path, files, *, env: dict, only: list[str] | None = None) -> dict:
    """Per-file and total counts and the survivors (with file:line, mutation, equivalence) of one run."""
    counts, survivors, by_file = {}, [], {}
    for rel in files:
        meta = workdir / "mutants" / f"{rel}.meta"
        codes = json.loads(meta.read_text())["exit_code_by_key"] if meta.exists() else {}
        if only is not None:
            codes = {k: v for k, v in codes.items() if k in only}
        by_file[rel] = {}
        for name, code in codes.items():
            status = _status(code)
            by_file[rel][status] = by_file[rel].get(status, 0) + 1
            counts[status] = counts.get(status, 0) + 1
            if status != "killed":
                survivors.append({"name": name, "file": rel, "status": status})
    diffs = {}
    if survivors:
        proc = subprocess.run([sys.executable, "-c", _DIFFS], cwd=workdir, env=env, capture_output=True, text=True,
                              input=json.dumps([[s["name"], s["file"]] for s in survivors]))
        diffs = json.loads(proc.stdout) if proc.returncode == 0 else {}
    for s in survivors:
        source = (workdir / s["file"]).read_text(encoding="utf-8").splitlines()
        s["diff"] = diffs.get(s["name"], "")
        s["original"], s["mutated"] = _describe(s["diff"])
        s["function"] = _function(s["name"])
        s["line"] = _line_of(source, s["function"], s["original"]) if s["original"] else None
        s["equivalent"] = mutation_equivalents.reason(s["file"], s["function"], s["original"], s["mutated"])
    total = sum(counts.values())
    return {"total": total, "counts": counts, "by_file": by_file, "survivors": survivors}


def score(res: dict) -> tuple[int, int, int, int, int, float]:
    """(mutants, killed, survived, timeouts, equivalent, % killed of the non-equivalent)."""
    c = res["counts"]
    eq = sum(1 for s in res["survivors"] if s["equivalent"])
    total, killed = res["total"], c.get("killed", 0)
    denom = total - eq
    return total, killed, c.get("survived", 0), c.get("timeout", 0), eq, (100.0 * killed / denom if denom else 100.0)


def summary_line(res: dict) -> str:
    total, killed, survived, timeouts, eq, pct = score(res)
    other = total - killed - survived - timeouts
    return (f"{res['module']}: {total} mutants, {killed} killed, {survived} survived ({eq} equivalent), "
            f"{timeouts} timeouts, {other} other; {100.0 * killed / max(total, 1):.1f} % killed, "
            f"{pct:.1f} % of the non-equivalent")


def log_text(res: dict) -> str:
    lines = [f"# bench_mutation {res['module']} {res['date']} {res['commit']}", f"uptime before: {res['uptime']}",
             f"uptime after:  {res['load_after']}", f"files: {' '.join(res['files'])}",
             f"tests: {' '.join(res['tests'])}", summary_line(res), "", "## survivors"]
    for s in res["survivors"]:
        lines += [f"{s['file']}:{s['line']} {s['name']} [{s['status']}]"
                  + (f" equivalent: {s['equivalent']}" if s["equivalent"] else ""), s["diff"], ""]
    return "\n".join(lines + ["## mutmut output", res["log"]])


def _latest(results: Path) -> list[dict]:
    latest: dict[str, dict] = {}
    for path in sorted(results.glob("bench_mutation-*.json")):
        res = json.loads(path.read_text())
        res["log_file"] = path.with_suffix(".txt").name
        for sv in res["survivors"]:  # the explanations as they are now
            sv["equivalent"] = mutation_equivalents.reason(sv["file"], sv["function"], sv["original"], sv["mutated"])
        key = res["module"]
        if key not in latest or (res["date"], res.get("stamp", "")) >= (latest[key]["date"], latest[key].get("stamp", "")):
            latest[key] = res
    return [latest[k] for k in sorted(latest)]


def _cell(text: str) -> str:
    return "`" + text.strip().replace("|", "\\|").replace("`", "'")[:110] + "`" if text.strip() else ""


def page(results: Path, modules=()) -> str:
    """The results page, from the newest log of each module (``modules`` with none are listed as not measured)."""
    rows = _latest(results)
    out = [mutation_equivalents.PAGE_HEAD, "",
           "| module | date | commit | load (uptime) | mutants | killed | survived | timeouts | equivalent "
           "| % killed | % killed of non-equivalent | log |", "|---" * 12 + "|"]
    for r in rows:
        total, killed, survived, timeouts, eq, pct = score(r)
        size = f"{total}" + (f" (seeded sample {r['seed']} of the module's {r.get('population') or '?'})"
                             if r.get("sample") else "")
        load = r["uptime"].split("load average:")[-1].strip()
        out.append(f"| {r['module']} | {r['date']} | {r['commit']} | {load} | {size} | {killed} | {survived} "
                   f"| {timeouts} | {eq} | {100.0 * killed / max(total, 1):.1f} % | {pct:.1f} % "
                   f"| `benchmarks/results/{r['log_file']}` |")
    missing = [m for m in modules if m not in {r["module"] for r in rows}]
    if missing:
        out += ["", "Not measured yet (no log in `benchmarks/results/`): " + ", ".join(missing) + "."]
    out += ["", "## Every remaining survivor", "",
            "| file:line | mutation (original → mutant) | status | why equivalent |", "|---|---|---|---|"]
    for r in rows:
        for s in r["survivors"]:
            where = f"{s['file']}:{s['line'] or '?'}"
            mutation = f"{_cell(s['original'])} → {_cell(s['mutated'])}"
            out.append(f"| {where} | {mutation} | {s['status']} | {s['equivalent'] or '**not shown equivalent**'} |")
    return "\n".join(out) + "\n"
