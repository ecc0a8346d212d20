"""The engine's layers drawn as SVG, from the layer list that ``tests/engine/test_layers.py``
enforces and the modules in the source tree (so the drawing cannot disagree with either)."""

from __future__ import annotations

import html
import importlib.util
from pathlib import Path

LAYER_TEST = Path("tests") / "engine" / "test_layers.py"
WIDTH, LINE, PAD, GAP = 920, 17, 10, 26


def layer_list(root: Path) -> list[tuple[str, list[str]]] | None:
    """``LAYERS`` of the layer test (bottom up), or None when the test or the list is missing."""
    path = root / LAYER_TEST
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location("lfgraph_docs_layer_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return list(getattr(module, "LAYERS", None) or []) or None


def modules_by_layer(root: Path, layers: list[tuple[str, list[str]]]) -> dict[str, list[str]]:
    """Every module of ``lfgraph/`` and each plugin package, in the layer of its longest prefix."""
    names = []
    for path in sorted((root / "lfgraph").rglob("*.py")):
        parts = ("lfgraph",) + path.relative_to(root / "lfgraph").with_suffix("").parts
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    plugins = root / "plugins" / "lfgraph_plugins"
    names += [f"lfgraph_plugins.{p.name}" for p in sorted(plugins.iterdir()) if (p / "__init__.py").exists()]
    prefixes = sorted(((p, name) for name, ps in layers for p in ps), key=lambda x: -len(x[0]))
    out: dict[str, list[str]] = {name: [] for name, _ in layers}
    for mod in names:
        for prefix, layer in prefixes:
            if mod == prefix or mod.startswith(prefix + "."):
                out[layer].append(mod)
                break
    return out


def _wrap(words: list[str], width_chars: int) -> list[str]:
    lines, current = [], ""
    for w in words:
        if current and len(current) + 3 + len(w) > width_chars:
            lines.append(current)
            current = w
        else:
            current = f"{current} · {w}" if current else w
    return lines + ([current] if current else [])


def layers_svg(root: Path) -> str:
    """The drawing: one box per layer, top layer first, an arrow saying which way imports go."""
    layers = layer_list(root)
    if layers is None:
        return ""
    members = modules_by_layer(root, layers)
    boxes, y = [], PAD
    for name, _ in reversed(layers):
        short = [m.removeprefix("lfgraph_plugins.").removeprefix("lfgraph.") or "lfgraph" for m in members[name]]
        lines = _wrap(short, 100)
        height = PAD * 2 + LINE * (len(lines) + 1)
        boxes.append((name, lines, y, height))
        y += height + GAP
    total = y - GAP + PAD
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{total}" '
           f'viewBox="0 0 {WIDTH} {total}" font-family="DejaVu Sans, sans-serif" font-size="12">',
           '<defs><marker id="a" markerWidth="10" markerHeight="8" refX="9" refY="4" orient="auto">'
           '<path d="M0,0 L10,4 L0,8 z" fill="#3f51b5"/></marker></defs>']
    for i, (name, lines, top, height) in enumerate(boxes):
        fill = "#fff8e1" if name == "plugin packages" else "#e8eaf6"
        out.append(f'<rect x="60" y="{top}" width="{WIDTH - 70}" height="{height}" rx="6" '
                   f'fill="{fill}" stroke="#3f51b5"/>')
        out.append(f'<text x="72" y="{top + PAD + 13}" font-weight="bold">{html.escape(name)}</text>')
        for k, line in enumerate(lines):
            out.append(f'<text x="84" y="{top + PAD + 13 + LINE * (k + 1)}" fill="#333">{html.escape(line)}</text>')
        if i + 1 < len(boxes):
            x = WIDTH // 2
            out.append(f'<line x1="{x}" y1="{top + height + 2}" x2="{x}" y2="{top + height + GAP - 3}" '
                       f'stroke="#3f51b5" stroke-width="2" marker-end="url(#a)"/>')
    out.append(f'<text x="30" y="{total // 2}" transform="rotate(-90 30 {total // 2})" text-anchor="middle" '
               f'fill="#3f51b5">imports go downward only</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- MkDocs events
ROOT = Path(__file__).resolve().parents[2]
IMAGE = "architecture-layers.svg"
MARKER = "<!-- generated: layers -->"


def on_files(files, config):
    from mkdocs.structure.files import File

    svg = layers_svg(ROOT)
    if svg:
        files.append(File.generated(config, IMAGE, content=svg))
    return files


def on_page_markdown(markdown, page, config, files):
    if MARKER not in markdown:
        return markdown
    if files.get_file_from_path(IMAGE) is None:
        return markdown.replace(MARKER, f"*(No layer list found in `{LAYER_TEST.as_posix()}`: nothing to draw.)*")
    depth = page.file.src_uri.count("/")
    return markdown.replace(MARKER, f"![the engine's layers, top to bottom]({'../' * depth}{IMAGE})")
