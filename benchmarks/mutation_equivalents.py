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
    ('lfgraph_plugins/viewer/page.py', 'write_viewer',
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
]

PAGE_HEAD = """# bench_mutation

`python benchmarks/bench_mutation.py [--module NAME ...]` — mutation testing with mutmut 3 of
the kernels of calibration, depth, panorama, viewer page generation, chunk I/O and integrity,
and the Lytro reader. Each mutant is one plausible one-line bug (an operator, a constant, a
comparison, an argument, a returned value changed); it is *killed* when a test that ran the
mutated function fails. The run is one worker under `nice -n 15`, each module's test selection
its fast tests (listed in `benchmarks/bench_mutation.py`, `MODULES`). mutmut does not mutate
decorated functions, so numba kernels (`@numba.njit`) and properties are outside its reach.

Goal: ≥ 85 % of the mutants killed per module, and every survivor killed by a test or shown
equivalent (the reason is in `benchmarks/mutation_equivalents.py` and in the table below).
The table is rewritten by the benchmark from each module's newest log in `benchmarks/results/`."""


def reason(file: str, function: str, original: str, mutated: str) -> str | None:
    """Why the mutant is equivalent, or None when it is not known to be."""
    for f, fn, orig, mut, why in EQUIVALENT:
        if f == file and fn == function and orig.strip() == original.strip() and mut.strip() == mutated.strip():
            return why
    return None
