"""Surviving mutants of :mod:`bench_mutation` shown equivalent: no input can tell them from the original.

Each entry: (file, function, original line, mutated line, why). A survivor matches when its file
and function are the entry's and its changed lines, stripped, are the entry's; mutant numbers
are not used, so the entries hold across renumbering.
"""

from __future__ import annotations

_UTF8 = ('Python reads and writes text files in UTF-8 here whatever `encoding` names (UTF-8 locale, as on every machine and CI of this project), and codec names are case-insensitive: the bytes written are the same')

EQUIVALENT: list[tuple[str, str, str, str, str]] = [
    ('lfgraph_plugins/viewer/page.py', '_jpeg',
     'ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(image[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])',
     'ok, buf = cv2.imencode(".JPG", np.ascontiguousarray(image[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])',
     'OpenCV matches the extension case-insensitively: the same JPEG encoder and bytes'),
    ('lfgraph_plugins/viewer/page.py', '_alpha_map_json',
     '"data": base64.b64encode(q.tobytes()).decode("ascii")}',
     '"data": base64.b64encode(q.tobytes()).decode("ASCII")}',
     'codec names are case-insensitive: the same decoder'),
    ('lfgraph_plugins/viewer/page.py', '_write_levels',
     '"src": "data:image/jpeg;base64," + base64.b64encode(data).decode("ascii")})',
     '"src": "data:image/jpeg;base64," + base64.b64encode(data).decode("ASCII")})',
     'codec names are case-insensitive: the same decoder'),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "scene.js").write_text("window.LFGRAPH_SCENE = " + json.dumps(scene) + ";\\n", encoding="utf-8")',
     '(folder / "scene.js").write_text("window.LFGRAPH_SCENE = " + json.dumps(scene) + ";\\n", encoding=None)',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "scene.js").write_text("window.LFGRAPH_SCENE = " + json.dumps(scene) + ";\\n", encoding="utf-8")',
     '(folder / "scene.js").write_text("window.LFGRAPH_SCENE = " + json.dumps(scene) + ";\\n", )',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "scene.js").write_text("window.LFGRAPH_SCENE = " + json.dumps(scene) + ";\\n", encoding="utf-8")',
     '(folder / "scene.js").write_text("window.LFGRAPH_SCENE = " + json.dumps(scene) + ";\\n", encoding="UTF-8")',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding="utf-8")',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding=None)',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding="utf-8")',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), )',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding="utf-8")',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding=None), encoding="utf-8")',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding="utf-8")',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="UTF-8"), encoding="utf-8")',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding="utf-8")',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding="UTF-8")',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(encoding="utf-8"), encoding="utf-8")',
     '(folder / "viewer.js").write_text((static / "viewer.js").read_text(), encoding="utf-8")',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     'page = (static / "index.html").read_text(encoding="utf-8").replace("__TITLE__", html.escape(title))',
     'page = (static / "index.html").read_text(encoding=None).replace("__TITLE__", html.escape(title))',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     'page = (static / "index.html").read_text(encoding="utf-8").replace("__TITLE__", html.escape(title))',
     'page = (static / "index.html").read_text(encoding="UTF-8").replace("__TITLE__", html.escape(title))',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     'page = (static / "index.html").read_text(encoding="utf-8").replace("__TITLE__", html.escape(title))',
     'page = (static / "index.html").read_text().replace("__TITLE__", html.escape(title))',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / PAGE).write_text(page, encoding="utf-8")',
     '(folder / PAGE).write_text(page, encoding=None)',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / PAGE).write_text(page, encoding="utf-8")',
     '(folder / PAGE).write_text(page, )',
     _UTF8),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '(folder / PAGE).write_text(page, encoding="utf-8")',
     '(folder / PAGE).write_text(page, encoding="UTF-8")',
     _UTF8),
    ('lfgraph/store/chunkread.py', '_pool',
     '_executor = ThreadPoolExecutor(IO_THREADS, thread_name_prefix="lfgraph-chunkread")',
     '_executor = ThreadPoolExecutor(IO_THREADS, thread_name_prefix="XXlfgraph-chunkreadXX")',
     "the reader threads' name: no value, file or message depends on it"),
    ('lfgraph/store/chunkread.py', '_read_chunk',
     'got += n',
     'got = n',
     "a regular file's unbuffered read/write moves the whole request in one call on Linux (below 2 GiB; chunks are far smaller), so the loop runs once and `=` and `+=` give the same count"),
    ('lfgraph/store/chunkwrite.py', 'write_raw_chunks',
     'written += f.write(data[written:])',
     'written = f.write(data[written:])',
     "a regular file's unbuffered read/write moves the whole request in one call on Linux (below 2 GiB; chunks are far smaller), so the loop runs once and `=` and `+=` give the same count"),
    ('lfgraph/store/chunkwrite.py', 'write_raw_chunks',
     'full = np.full(chunks, fill_value(fill, dtype), dtype=dtype)',
     'full = np.full(chunks, fill_value(fill, None), dtype=dtype)',
     '`fill_value` does not use its dtype argument (the value is cast by `np.full(..., dtype=dtype)`)'),
    ('lfgraph/store/chunkwrite.py', 'write_raw_chunks',
     'if workers < 2 or len(indices) < 2:',
     'if workers < 2 or len(indices) <= 2:',
     'how many threads write the chunks: each chunk file is written by one call of `one`, whatever the pool; the files are the same'),
    ('lfgraph/store/chunkwrite.py', 'write_raw_chunks',
     'with ThreadPoolExecutor(workers, thread_name_prefix="lfgraph-chunkwrite") as pool:',
     'with ThreadPoolExecutor(None, thread_name_prefix="lfgraph-chunkwrite") as pool:',
     'how many threads write the chunks: each chunk file is written by one call of `one`, whatever the pool; the files are the same'),
    ('lfgraph/store/chunkwrite.py', 'write_raw_chunks',
     'with ThreadPoolExecutor(workers, thread_name_prefix="lfgraph-chunkwrite") as pool:',
     'with ThreadPoolExecutor(workers, thread_name_prefix="XXlfgraph-chunkwriteXX") as pool:',
     "the writer threads' name: no value, file or message depends on it"),
    ('lfgraph/store/integrity.py', '_check_v2',
     'entries = doc.get("metadata", {}) if f.name == ".zmetadata" and isinstance(doc, dict) else {',
     'entries = doc.get("metadata", ) if f.name == ".zmetadata" and isinstance(doc, dict) else {',
     'a missing `metadata` gives None instead of {}: neither is a dict with items, both loop over nothing'),
    ('lfgraph/store/chunkread.py', '_fill',
     'if len(jobs) < 2 or IO_THREADS < 2:',
     'if len(jobs) < 2 and IO_THREADS < 2:',
     'whether the chunks of one read go through the thread pool or one after another: each job fills its own part of the output, the values are the same'),
    ('lfgraph/store/chunkread.py', '_chunk_into',
     'blosc.decompress(view[:-4], target)  # straight into the output, no copy',
     'blosc.decompress(view[:-5], target)  # straight into the output, no copy',
     "Blosc takes the compressed size from its own header, not from the buffer's length, and the byte left out is still in memory (the chunk's checksum follows it): the same bytes are decoded"),
    ('lfgraph/store/integrity.py', 'check_metadata',
     'v2 = list(_walk_named(path, V2_METADATA, files))',
     'v2 = list(_walk_named(path, V2_METADATA, ))',
     "`files` is the store's own `list_files` (check_store passes what it just listed): walking the folder again finds the same metadata files"),
    ('lfgraph/store/integrity.py', 'check_metadata',
     'if f == path / "zarr.json":',
     'if f == path / "XXzarr.jsonXX":',
     "the root's zarr.json is then read a second time in the loop: it is a group (checked just above), and only arrays are kept"),
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
     '"src": "data:image/jpeg;base64," + base64.b64encode(data).decode("ascii")})',
     '"src": "data:image/jpeg;base64," + base64.b64encode(data).decode("ASCII")})',
     'codec names are case-insensitive: the same decoder (the line was in write_viewer before 94b7a22)'),
]

PAGE_HEAD = """# bench_mutation

`python benchmarks/bench_mutation.py [--module NAME ...]` — mutation testing with mutmut 3 of
the kernels of calibration, depth, panorama, viewer page generation, chunk I/O and integrity,
and the Lytro reader. Each mutant is one plausible one-line bug (an operator, a constant, a
comparison, an argument, a returned value changed); it is *killed* when a test that ran the
mutated function fails. The run is one worker under `nice -n 15`, each module's test selection
its fast tests (listed in `benchmarks/bench_mutation.py`, `MODULES`). mutmut does not mutate
decorated functions, so numba kernels (`@numba.njit`) and properties are outside its reach.

A module's full run is the command without `--sample`; where the table says "seeded sample",
that many mutants drawn at random (the seed given) of the module's total were run, because a
full run of the larger modules takes hours on this shared 2-core machine (the end-to-end tests
that cover calibration and panorama take seconds per mutant); the sample's kill rate estimates
the module's, within about ±11 points (95 % interval, near 85 %) for 40 mutants, ±5 for 200.

Goal: ≥ 85 % of the mutants killed per module, and every survivor killed by a test or shown
equivalent (the reason is in `benchmarks/mutation_equivalents.py` and in the table below).
The table is rewritten by the benchmark from each module's newest log in `benchmarks/results/`."""


def reason(file: str, function: str, original: str, mutated: str) -> str | None:
    """Why the mutant is equivalent, or None when it is not known to be."""
    for f, fn, orig, mut, why in EQUIVALENT:
        if f == file and fn == function and orig.strip() == original.strip() and mut.strip() == mutated.strip():
            return why
    return None
