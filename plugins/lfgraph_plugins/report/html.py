"""Kernel: the pieces of a self-contained HTML page — tables, figures, plots, the page itself.

Everything is inlined (PNG as base64 data URIs, CSS in the page, no script, no font or URL
fetched), so a report opens offline from disk and can be mailed as one file.
"""

from __future__ import annotations

import base64
import html
import io
from dataclasses import dataclass, field

import numpy as np

#: ``(label, tooltip)`` of a table's column; a plain string is a label without a tooltip.
Column = tuple[str, str] | str


@dataclass
class Section:
    """One titled block of generic tables and figures (an input no card shows)."""

    title: str
    tables: list[tuple[str, list[str], list[list[str]]]] = field(default_factory=list)
    figures: list[tuple[str, bytes]] = field(default_factory=list)  # caption, PNG bytes
    notes: list[str] = field(default_factory=list)


def esc(text) -> str:
    """HTML-escape ``text`` (any object, via ``str``)."""
    return html.escape(str(text))


def fmt(value, *, digits: int = 4, signed: bool = False) -> str:
    """Format a table cell: floats to ``digits`` significant digits, NaN as an em dash, escaped."""
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return "—"
        value = float(value) + 0.0  # no "-0"
        return f"{value:+.{digits}g}" if signed else f"{value:.{digits}g}"
    if isinstance(value, (np.integer,)):
        value = int(value)
    return esc(value)


def data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode()


def png_bytes(image: np.ndarray, *, percentile: float | None = None) -> bytes:
    """Encode a linear float image (grey or RGB) as 8-bit sRGB PNG bytes.

    ``percentile`` (e.g. 99.5) scales the image so that this percentile of its finite values is
    white — for camera data whose level is arbitrary; ``None`` keeps ``[0, 1]``. An image with
    other than 3 channels shows its first channel.
    """
    from lfgraph_plugins.export.png import encode_png

    img = np.nan_to_num(np.asarray(image, dtype=np.float32))
    if img.ndim == 3 and img.shape[2] != 3:
        img = img[..., 0]
    exposure = 1.0
    if percentile is not None:
        high = float(np.percentile(img, percentile)) if img.size else 1.0
        exposure = 1.0 / high if high > 0 else 1.0
    return encode_png(img, transfer="srgb", exposure=exposure)


def figure(png: bytes, caption: str, *, alt: str, width: int | None = None, overlay: str = "") -> str:
    """``<figure>`` with the image (``overlay``: an SVG drawn over it, same coordinates)."""
    style = f" style='width:{int(width)}px'" if width else ""
    img = f"<img src='{data_uri(png)}' alt='{esc(alt)}'>"
    if overlay:
        img = f"<div class='over'>{img}{overlay}</div>"
    return f"<figure{style}>{img}<figcaption>{caption}</figcaption></figure>"


def table(caption: str, header: list[Column], rows: list[list[str]], *, note: str = "") -> str:
    """An HTML table; cells are already-formatted HTML (see :func:`fmt`)."""
    cells = []
    for col in header:
        label, tip = (col, "") if isinstance(col, str) else col
        cells.append(f"<th title='{esc(tip)}'>{esc(label)}</th>" if tip else f"<th>{esc(label)}</th>")
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    foot = f"<p class='note'>{note}</p>" if note else ""
    return f"<table><caption>{esc(caption)}</caption><tr>{''.join(cells)}</tr>{body}</table>{foot}"


def line_plot(x: np.ndarray, series: dict[str, np.ndarray], *, xlabel: str, ylabel: str,
              marks: dict[str, float] | None = None, truth: dict[str, float] | None = None,
              title: str = "") -> bytes:
    """A matplotlib (Agg) line plot as PNG bytes.

    ``marks`` draws a dashed vertical line per series (the chosen value) and ``truth`` a dotted
    one (a ground truth), in the series' colour.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    for name, y in series.items():
        line, = ax.plot(x, y, marker=".", label=name)
        for values, style in ((marks, "--"), (truth, ":")):
            if values and name in values and np.isfinite(values[name]):
                ax.axvline(values[name], color=line.get_color(), ls=style, lw=1.0)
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


def section_html(sec: Section) -> str:
    """A generic section: notes, tables, figures."""
    parts = [f"<section><h3>{esc(sec.title)}</h3>"]
    parts += [f"<p>{esc(n)}</p>" for n in sec.notes]
    parts += [table(caption, list(header), rows) for caption, header, rows in sec.tables]
    parts += [figure(png, esc(caption), alt=caption) for caption, png in sec.figures]
    parts.append("</section>")
    return "\n".join(parts)


_CSS = """body{font-family:system-ui,'DejaVu Sans',sans-serif;margin:1.5em auto;max-width:78em;
padding:0 1em;color:#222}h1{font-size:1.6em}h2{border-bottom:2px solid #446;padding-bottom:.2em}
.card{border:1px solid #ccd;border-radius:6px;padding:.5em 1.2em 1em;margin:1em 0 2em;
background:#fbfbfd}.meta{color:#555;font-size:.9em}
table{border-collapse:collapse;margin:.5em 0 .3em}td,th{border:1px solid #bbb;padding:.2em .6em;
text-align:right}td:first-child{text-align:left}th{background:#e8e8f0}
caption{text-align:left;font-weight:bold;padding:.3em 0}.note{font-size:.85em;color:#555;margin:.2em 0 1.2em}
figure{display:inline-block;margin:.4em .8em .4em 0;vertical-align:top}figcaption{font-size:.85em}
img{max-width:100%;border:1px solid #ccc;display:block}figure[style] img{width:100%}.over{position:relative}
.over svg{position:absolute;left:0;top:0;width:100%;height:100%}
.crops figure{max-width:16em}.paper td.ours{background:#eef6ee}.paper td.theirs{background:#f6f0e8}"""


def page(title: str, blocks: list[str]) -> str:
    """Return the whole page: a title and the given HTML blocks."""
    return "\n".join([f"<!doctype html><html lang='en'><head><meta charset='utf-8'>"
                      f"<meta name='viewport' content='width=device-width'><title>{esc(title)}</title>"
                      f"<style>{_CSS}</style></head><body><h1>{esc(title)}</h1>", *blocks, "</body></html>"])
