"""Kernel: render tables, line plots and image grids into one self-contained HTML page.

Everything is inlined (PNG as base64 data URIs, CSS in the page), so the report opens offline.
"""

from __future__ import annotations

import base64
import html
import io
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Section:
    """One titled block of the report."""

    title: str
    tables: list[tuple[str, list[str], list[list[str]]]] = field(default_factory=list)
    figures: list[tuple[str, bytes]] = field(default_factory=list)  # caption, PNG bytes
    notes: list[str] = field(default_factory=list)


def fmt(value) -> str:
    """Format a table cell: floats with 4 significant digits, NaN as an em dash."""
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return "—"
        return f"{value:.4g}"
    return html.escape(str(value))


def png_bytes(image: np.ndarray) -> bytes:
    """Encode a linear float image in [0, 1] (grey or RGB) as 8-bit sRGB PNG bytes.

    An image with other than 3 channels shows its first channel.
    """
    from lfgraph_plugins.export.png import encode_png

    img = np.nan_to_num(np.asarray(image, dtype=np.float32))
    if img.ndim == 3 and img.shape[2] != 3:
        img = img[..., 0]
    return encode_png(img, transfer="srgb")


def line_plot(x: np.ndarray, series: dict[str, np.ndarray], *, xlabel: str, ylabel: str,
              marks: dict[str, float] | None = None, title: str = "") -> bytes:
    """A matplotlib (Agg) line plot as PNG bytes; ``marks`` draws a vertical line per series."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    for name, y in series.items():
        line, = ax.plot(x, y, marker=".", label=name)
        if marks and name in marks and np.isfinite(marks[name]):
            ax.axvline(marks[name], color=line.get_color(), ls="--", lw=0.8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:75em}
table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #bbb;padding:.2em .6em;
text-align:right}th{background:#eee}caption{text-align:left;font-weight:bold;padding:.3em 0}
figure{display:inline-block;margin:.4em;vertical-align:top}figcaption{font-size:.85em}
img{max-width:36em;border:1px solid #ccc}h2{border-bottom:1px solid #ccc}"""


def render_html(title: str, sections: list[Section]) -> str:
    """Return the whole report page."""
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
             f"<style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>"]
    for sec in sections:
        parts.append(f"<h2>{html.escape(sec.title)}</h2>")
        parts += [f"<p>{html.escape(n)}</p>" for n in sec.notes]
        for caption, header, rows in sec.tables:
            parts.append(f"<table><caption>{html.escape(caption)}</caption><tr>"
                         + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
            parts += ["<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows]
            parts.append("</table>")
        for caption, png in sec.figures:
            data = base64.b64encode(png).decode()
            parts.append(f"<figure><img src='data:image/png;base64,{data}'>"
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts)
