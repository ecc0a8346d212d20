"""Audit: hostile stores, kills and concurrent runs against ``lfgraph run`` / ``inspect``.

    python benchmarks/audit_stores.py

Each case damages a toy workdir the way a user, a disk or a crash would, runs lfgraph, and
classifies the outcome against the truth written here (a clean run's stores, bit for bit, and
the bytes of every file the case put there):

* **handled** — exit 0, every store verifies and equals the clean run's (recomputed or reused);
* **clear** — non-zero exit and a message naming the damaged path;
* **unclear** — non-zero exit without naming it; **hang** — no end within the deadline;
* **silent wrong** — exit 0 but a store differs from the truth or fails verification, or an
  error was expected and none came; **data lost** — a file the case put there changed or went.

Prints one table row per category (stores, kills, concurrency) and every case's outcome.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout: this tree's lfgraph
from lfgraph.testing.toyplugins import GATE_PLUGIN, TOY_CATALOG, TOY_PLUGIN, install_distribution  # noqa: E402

PIPELINE = """\
catalog: catalog.yaml
captures: [cap-a]
workdir: work
stages:
  scaled:
    plugin: toy-scale
    inputs: {{lf: source}}
    params: {{factor: 3.0}}
  note:
    plugin: toy-note
    inputs: {{lf: scaled}}
  gate:
    plugin: toy-gate
    inputs: {{lf: scaled}}
    params: {{started: '{started}', release: '{release}'}}
  mean:
    plugin: toy-mean
    inputs: {{lf: gate}}
"""
NODES = ("source", "scaled", "note", "gate", "mean")
DEADLINE = 120


def _digest(folder: Path) -> dict[str, str]:
    """sha-256 of every data file of every store (markers, locks and side files aside)."""
    out = {}
    for node in NODES:
        store = folder / f"{node}.zarr"
        for f in sorted(store.rglob("*")) if store.is_dir() else []:
            if f.is_file() and f.name != ".lfgraph-owner.json" and f.name != "zarr.json":
                out[f.relative_to(folder).as_posix()] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def _user_files(paths: list[Path]) -> dict[str, str]:
    out = {}
    for p in paths:
        for f in ([p] if p.is_file() else sorted(p.rglob("*")) if p.is_dir() else []):
            if f.is_file():
                out[str(f)] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


class Project:
    def __init__(self, root: Path, site: Path):
        self.root, self.site = root, site
        root.mkdir(parents=True)
        (root / "catalog.yaml").write_text(TOY_CATALOG)
        self.events = root / "events"
        self.events.mkdir()
        self.write_pipeline()
        self.cap = root / "work" / "cap-a"

    def write_pipeline(self, started="", release=""):
        (self.root / "pipeline.yaml").write_text(PIPELINE.format(started=started, release=release))

    def env(self):
        from importlib.metadata import entry_points

        names = sorted({e.name for e in entry_points(group="lfgraph")} - {"toy", "gate"})
        return {**os.environ, "PYTHONPATH": f"{self.site}:{os.environ.get('PYTHONPATH', '')}",
                "LFGRAPH_DISABLE_PLUGINS": ",".join(names)}

    def popen(self, *args):
        return subprocess.Popen([sys.executable, "-m", "lfgraph", *args], cwd=self.root, env=self.env(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def run(self, *extra) -> tuple[int | None, str]:
        proc = self.popen("run", str(self.root / "pipeline.yaml"), "--no-progress", *extra)
        try:
            out, err = proc.communicate(timeout=DEADLINE)
        except subprocess.TimeoutExpired:
            proc.kill()
            return None, "hang"
        return proc.returncode, out + err

    def inspect(self, store: Path, *extra) -> tuple[int | None, str]:
        proc = self.popen("inspect", str(store), *extra)
        out, err = proc.communicate(timeout=DEADLINE)
        return proc.returncode, out + err


def _verified(cap: Path) -> bool:
    from lfgraph.store.integrity import StoreError, check_store

    try:
        for node in NODES:
            check_store(cap / f"{node}.zarr", chunks=True)
    except StoreError:
        return False
    return True


def _first_chunk(store: Path) -> Path:
    return next(p for p in sorted(store.rglob("*")) if p.is_file() and "/c/" in p.as_posix())


def _flip(f: Path, at: float = 0.5):
    data = bytearray(f.read_bytes())
    data[int(len(data) * at)] ^= 0x04
    f.write_bytes(bytes(data))


def _edit_json(f: Path, change):
    doc = json.loads(f.read_text())
    change(doc)
    f.write_text(json.dumps(doc))


def store_cases():
    """(name, kind, damage(project) -> (path named, user files)) for damaged stores."""
    def flip(node, at):
        return lambda p: (_flip(_first_chunk(p.cap / f"{node}.zarr"), at), (p.cap / f"{node}.zarr", []))[1]

    def truncate(p):
        c = _first_chunk(p.cap / "scaled.zarr")
        c.write_bytes(c.read_bytes()[:-7])
        return p.cap / "scaled.zarr", []

    def delete_chunk(p):
        _first_chunk(p.cap / "scaled.zarr").unlink()
        return p.cap / "scaled.zarr", []

    def meta(key, value):
        def damage(p):
            _edit_json(p.cap / "scaled.zarr" / "lf" / "zarr.json", lambda d: d.__setitem__(key, value))
            return p.cap / "scaled.zarr", []
        return damage

    def root_attr(p):
        _edit_json(p.cap / "scaled.zarr" / "zarr.json",
                   lambda d: d["attributes"].__setitem__("lfgraph:fingerprint", "forged"))
        return p.cap / "scaled.zarr", []

    def extra_chunk(p):
        f = p.cap / "scaled.zarr" / "lf" / "c" / "9"
        f.mkdir(parents=True)
        (f / "0").write_bytes(b"\0" * 16)
        return f / "0", [f / "0"]

    def marker(content):
        def damage(p):
            m = p.cap / "scaled.zarr" / ".lfgraph-owner.json"
            if content is None:
                m.unlink()
            else:
                m.write_text(content)
            return p.cap / "scaled.zarr", [p.cap / "scaled.zarr"]
        return damage

    def replace_with(kind):
        def damage(p):
            path = p.cap / ("scaled.files" if kind == "files-folder" else "scaled.zarr")
            if path.exists():
                shutil.rmtree(path)
            if kind == "file":
                path.write_text("thesis")
            elif kind in ("folder", "files-folder"):
                path.mkdir()
                (path / "mine.txt").write_text("mine")
            elif kind == "empty":
                path.mkdir()
            elif kind == "symlink":
                (p.root / "elsewhere").mkdir()
                (p.root / "elsewhere" / "keep").write_text("keep")
                path.symlink_to(p.root / "elsewhere")
                return path, [p.root / "elsewhere"]
            return path, [path]
        return damage

    def user_side_file(p):
        f = p.cap / "note.files" / "mine.txt"
        f.write_text("mine")
        pipeline = p.root / "pipeline.yaml"  # note recomputes: its folder would be replaced
        pipeline.write_text(pipeline.read_text().replace("plugin: toy-note", "plugin: toy-note\n    params: {text: v2}"))
        return f, [f]

    def pickled_v2(p):
        import numcodecs
        import numpy as np

        store = p.cap / "mean.zarr"
        attrs = json.loads((store / "zarr.json").read_text())["attributes"]
        shutil.rmtree(store)
        store.mkdir()
        (store / ".zgroup").write_text('{"zarr_format": 2}')
        (store / ".zattrs").write_text(json.dumps(attrs))
        (store / "roi").mkdir()
        (store / "roi" / ".zarray").write_text(json.dumps(
            {"zarr_format": 2, "shape": [1], "chunks": [1], "dtype": "|O", "compressor": None,
             "filters": [{"id": "pickle"}], "fill_value": 0, "order": "C"}))
        (store / "roi" / ".zattrs").write_text('{"_ARRAY_DIMENSIONS": ["roi"]}')
        (store / "roi" / "0").write_bytes(numcodecs.Pickle().encode(np.array(["x"], dtype=object)))
        return store, [store]

    def v3_codec(name, field="codecs"):
        def damage(p):
            from lfgraph.store.integrity import store_manifest
            from lfgraph.store.ownership import write_marker

            store = p.cap / "scaled.zarr"
            f = store / "lf" / "zarr.json"
            if field == "codecs":
                _edit_json(f, lambda d: d["codecs"].insert(1, {"name": name}))
            else:
                _edit_json(f, lambda d: d.__setitem__("data_type", name))
            _edit_json(store / "zarr.json", lambda d: d["consolidated_metadata"]["metadata"]["lf"].update(
                json.loads(f.read_text())))
            marker = json.loads((store / ".lfgraph-owner.json").read_text())
            write_marker(store, "store", **{k: v for k, v in marker.items() if k not in ("written_by", "kind", "state")}
                         | {"files": store_manifest(store)})  # a forger who also rewrites the manifest
            return store, []
        return damage

    return [
        ("bit flip, data chunk, middle", "handled", flip("scaled", 0.5)),
        ("bit flip, data chunk, start", "handled", flip("scaled", 0.05)),
        ("bit flip, data chunk, checksum bytes", "handled", flip("scaled", 0.999)),
        ("bit flip, reader's store", "handled", flip("source", 0.5)),
        ("bit flip, last node's store", "handled", flip("mean", 0.5)),
        ("truncated chunk", "handled", truncate),
        ("deleted chunk (zarr would read fill value)", "handled", delete_chunk),
        ("array metadata: fill_value edited", "handled", meta("fill_value", 7.0)),
        ("array metadata: shape edited", "handled", meta("shape", [1, 1, 1, 1, 1])),
        ("root attrs: fingerprint forged", "handled", root_attr),
        ("v3 codec numcodecs.pickle, manifest forged", "handled", v3_codec("numcodecs.pickle")),
        ("v3 data type object, manifest forged", "handled", v3_codec("object", "data_type")),
        ("extra chunk file inside a store", "clear", extra_chunk),
        ("store marker deleted", "clear", marker(None)),
        ("store marker garbage", "clear", marker("{not json")),
        ("store marker of another program", "clear", marker('{"written_by": "someone"}')),
        ("plain file named .zarr", "clear", replace_with("file")),
        ("plain folder named .zarr", "clear", replace_with("folder")),
        ("empty folder named .zarr", "clear", replace_with("empty")),
        ("symlink named .zarr", "clear", replace_with("symlink")),
        ("user folder named .files", "clear", replace_with("files-folder")),
        ("user file inside lfgraph's .files", "clear", user_side_file),
        ("zarr v2 store, pickled coord, lfgraph attrs", "clear", pickled_v2),
    ]


def classify(kind, code, text, path, before_user, after_user, truth, cap):
    if code is None:
        return "hang"
    if before_user != after_user:
        return "data lost"
    if kind == "clear":
        if code == 0:
            return "silent wrong"
        return "clear" if str(path) in text else "unclear"
    if code != 0:
        return "unclear"
    return "handled" if _digest(cap) == truth and _verified(cap) else "silent wrong"


def main() -> None:
    results: dict[str, list[tuple[str, str]]] = {"stores": [], "kills": [], "concurrency": []}
    with tempfile.TemporaryDirectory(prefix="audit-stores-") as tmp:
        tmp = Path(tmp)
        site = tmp / "site"
        install_distribution(site, "toyplug", {"toy": "toyplug"}, {"toyplug": TOY_PLUGIN})
        install_distribution(site, "gateplug", {"gate": "gateplug"}, {"gateplug": GATE_PLUGIN})
        sys.path.insert(0, str(site))
        clean = Project(tmp / "clean", site)
        assert clean.run()[0] == 0
        truth = _digest(clean.cap)
        for i, (name, kind, damage) in enumerate(store_cases()):
            proj = Project(tmp / f"s{i}", site)
            shutil.copytree(clean.root / "work", proj.root / "work")
            path, user = damage(proj)
            before = _user_files(user)
            code, text = proj.run()
            if kind == "clear" and "pickle" in name:  # inspect must refuse it too, env or not
                env_code, env_text = proj.inspect(path)
                text += env_text
                code = code if env_code else 0
            results["stores"].append((name, classify(kind, code, text, path, before, _user_files(user), truth, proj.cap)))
        for name, outcome in kill_cases(tmp, site, clean, truth):
            results["kills"].append((name, outcome))
        for name, outcome in concurrency_cases(tmp, site, clean, truth):
            results["concurrency"].append((name, outcome))
    cols = ("handled", "clear", "unclear", "hang", "silent wrong", "data lost")
    print(f"{'category':12s} {'tried':>5s} " + " ".join(f"{c:>12s}" for c in cols))
    for cat, rows in results.items():
        counts = [sum(o == c for _, o in rows) for c in cols]
        print(f"{cat:12s} {len(rows):5d} " + " ".join(f"{n:12d}" for n in counts))
    for cat, rows in results.items():
        for name, outcome in rows:
            print(f"  {cat:11s} {outcome:12s} {name}")


def kill_cases(tmp, site, clean, truth):
    from lfgraph.store import replace as store_mod
    from lfgraph.store.ownership import write_marker

    out = []
    # SIGKILL of a real run in the middle of a stage, then a rerun
    for sig in (signal.SIGKILL, signal.SIGTERM):
        proj = Project(tmp / f"k{sig}", site)
        started, release = proj.events / "started", proj.events / "release"
        proj.write_pipeline(started=started, release=release)
        proc = proj.popen("run", str(proj.root / "pipeline.yaml"), "--no-progress")
        deadline = time.monotonic() + DEADLINE
        while not started.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        proc.send_signal(sig)
        proc.communicate(timeout=DEADLINE)
        release.touch()
        code, text = proj.run()
        leftovers = [p for p in proj.cap.rglob(".*") if "~" in p.name]
        ok = code == 0 and not leftovers
        digest_ok = {k: v for k, v in _digest(proj.cap).items()} == truth and _verified(proj.cap)
        out.append((f"{signal.Signals(sig).name} mid-stage, rerun", "handled" if ok and digest_ok else
                    ("silent wrong" if code == 0 else "unclear")))
    # leftovers of dead writers: PID 1, a dead PID, our own PID; a moved-aside store
    for pid_name, pid in (("PID 1", 1), ("own PID", os.getpid()), ("dead PID", 999_999)):
        proj = Project(tmp / f"l{pid}", site)
        shutil.copytree(clean.root / "work", proj.root / "work")
        tmp_dir = proj.cap / f".scaled.zarr.tmp~{store_mod.HOST}~{pid}~0badc0de"
        tmp_dir.mkdir()
        write_marker(tmp_dir, "store", state="writing")
        (proj.cap / "scaled.zarr").rename(proj.cap / f".scaled.zarr.old~{store_mod.HOST}~{pid}~0badc0de")
        code, _ = proj.run()
        left = [p for p in proj.cap.rglob(".*") if "~" in p.name]
        good = code == 0 and not left and _digest(proj.cap) == truth
        out.append((f"killed writer's temporaries ({pid_name}) + moved-aside store", "handled" if good else "unclear"))
    proj = Project(tmp / "alien", site)
    shutil.copytree(clean.root / "work", proj.root / "work")
    alien = proj.cap / f".scaled.zarr.tmp~{store_mod.HOST}~999999~00000000"
    alien.mkdir()
    (alien / "mine.txt").write_text("mine")
    before = _user_files([alien])
    code, _ = proj.run()
    out.append(("look-alike temporary without lfgraph's marker", "data lost" if _user_files([alien]) != before
                else ("handled" if code == 0 else "unclear")))
    return out


def concurrency_cases(tmp, site, clean, truth):
    out = []
    for flags, n in (((), 2), (("--force",), 2), ((), 3), (("--force",), 3)):
        proj = Project(tmp / f"c{len(flags)}{n}", site)
        started, release = proj.events / "started", proj.events / "release"
        proj.write_pipeline(started=started, release=release)
        first = proj.popen("run", str(proj.root / "pipeline.yaml"), "--no-progress", *flags)
        deadline = time.monotonic() + DEADLINE
        while not started.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        others = [proj.popen("run", str(proj.root / "pipeline.yaml"), "--no-progress", *flags) for _ in range(n - 1)]
        waiting = 0
        for proc in others:  # each later run says it waits before the gate is released
            for line in proc.stderr:
                if "waiting for another lfgraph run" in line:
                    waiting += 1
                    break
        release.touch()
        codes = []
        for proc in [first] + others:
            try:
                proc.communicate(timeout=DEADLINE)
                codes.append(proc.returncode)
            except subprocess.TimeoutExpired:
                proc.kill()
                codes.append(None)
        name = f"{n} runs at once {' '.join(flags) or '(plain)'}"
        if None in codes:
            out.append((name, "hang"))
        elif any(codes) or waiting != n - 1:
            out.append((name, "unclear"))
        else:
            out.append((name, "handled" if _digest(proj.cap) == truth and _verified(proj.cap) else "silent wrong"))
    # a run while another process verifies every store (readers never block each other's reuse)
    proj = Project(tmp / "cverify", site)
    shutil.copytree(clean.root / "work", proj.root / "work")
    inspectors = [proj.popen("inspect", "--verify", str(proj.cap / f"{n}.zarr")) for n in NODES]
    code, _ = proj.run("--force")
    codes = [p.wait(timeout=DEADLINE) for p in inspectors]
    out.append(("--force run while 5 inspect --verify read", "handled" if code == 0 and not any(codes)
                and _digest(proj.cap) == truth else "unclear"))
    return out


if __name__ == "__main__":
    with contextlib.redirect_stderr(io.StringIO()) if False else contextlib.nullcontext():
        main()
