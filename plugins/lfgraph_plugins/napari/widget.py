"""The dock widget: refocus the loaded light field at a slider's α, and the Tenengrad curve of a
drawn rectangle with its best α.

The numbers come from the project's own kernels (:func:`lfgraph_plugins.refocus.shift_sum.focal_stack`,
Tenengrad of :mod:`lfgraph_plugins.quality.metrics`), so the refocused layer equals the
focal-stack stage's slice at that α. :func:`refocus_layer` and :func:`rectangle_curve` are the
widget's logic without Qt.
"""

from __future__ import annotations

import numpy as np

REFOCUSED_LAYER = "refocused"


def _light_field(layer) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lf, u, v)`` of a light-field image layer (as :mod:`.layers` builds it)."""
    meta = getattr(layer, "metadata", {}) or {}
    if meta.get("lfgraph") != "light-field":
        raise ValueError(f"layer {getattr(layer, 'name', layer)!r} is not an lfgraph light field")
    lf = np.asarray(layer.data, dtype=np.float32)
    if lf.ndim == 4:
        lf = lf[..., None]
    return lf, np.asarray(meta["u"], float), np.asarray(meta["v"], float)


def refocus_layer(layer, alpha: float) -> np.ndarray:
    """The light field of ``layer`` refocused at ``alpha``: ``(y, x, channel)``, or ``(y, x)`` for grey."""
    from lfgraph_plugins.refocus.shift_sum import focal_stack

    lf, u, v = _light_field(layer)
    if not np.isfinite(alpha):
        raise ValueError(f"α must be finite, got {alpha}")
    stack, _ = focal_stack(lf, alphas=[float(alpha)], u=u, v=v)
    return stack[0] if stack.shape[-1] == 3 else stack[0, ..., 0]


def rectangle_box(shapes_layer) -> list[int]:
    """``[y0, y1, x0, x1]`` of the last rectangle of a shapes layer (its last two axes)."""
    if shapes_layer is None or len(shapes_layer.data) == 0:
        raise ValueError("draw a rectangle on a shapes layer first")
    corners = np.asarray(shapes_layer.data[-1])[:, -2:]
    (y0, x0), (y1, x1) = np.floor(corners.min(axis=0)), np.ceil(corners.max(axis=0))
    return [int(y0), int(y1), int(x0), int(x1)]


def rectangle_curve(layer, box: list[int], alphas) -> tuple[np.ndarray, np.ndarray, float | None]:
    """Tenengrad of ``box`` at each α, and the best α (None at the grid's end: it may lie outside).

    Returns
    -------
    alphas, values : numpy.ndarray
    best : float or None
    """
    from lfgraph.params import check_roi
    from lfgraph_plugins.alpha_search.search import parabola_peak, roi_sharpness

    lf, u, v = _light_field(layer)
    roi = check_roi("rectangle", box, lf.shape[2:4])
    alphas = np.asarray(alphas, dtype=np.float64)
    values = roi_sharpness(lf, u=u, v=v, roi=roi, alphas=alphas)
    k = int(np.argmax(values))
    best = None if k in (0, alphas.size - 1) else parabola_peak(alphas, values, halfwidth=float(np.diff(alphas).min()))
    return alphas, values, best




class RefocusWidget:
    """The dock widget: a light-field choice, an α slider and a Tenengrad-curve button (magicgui).

    napari instantiates it with the viewer (by the parameter name ``napari_viewer``); the Qt
    widget is :attr:`native` of the magicgui container :attr:`container`.

    Parameters
    ----------
    napari_viewer : napari.Viewer
    """

    def __init__(self, napari_viewer):
        from magicgui.widgets import ComboBox, Container, FloatSlider, Label, PushButton

        self.viewer = napari_viewer
        self.source = ComboBox(label="light field", choices=self._lf_layers)
        self.alpha = FloatSlider(label="α", min=-3.0, max=3.0, step=0.01, value=0.0)
        self.curve_button = PushButton(text="Tenengrad of the last rectangle")
        self.result = Label(value="")
        self.container = Container(widgets=[self.source, self.alpha, self.curve_button, self.result])
        self.native = self.container.native
        self.alpha.changed.connect(self.show)
        self.curve_button.changed.connect(self.curve)
        napari_viewer.layers.events.inserted.connect(lambda e: self.source.reset_choices())

    def _lf_layers(self, _=None) -> list[str]:
        return [lay.name for lay in self.viewer.layers if (lay.metadata or {}).get("lfgraph") == "light-field"]

    def show(self, value=None) -> None:
        """Refocus the chosen light field at the slider's α into the ``refocused`` layer."""
        if not self.source.value:
            self.result.value = "open an lfgraph light field first"
            return
        image = refocus_layer(self.viewer.layers[self.source.value], float(self.alpha.value))
        if REFOCUSED_LAYER in self.viewer.layers:
            self.viewer.layers[REFOCUSED_LAYER].data = image
        else:
            self.viewer.add_image(image, name=REFOCUSED_LAYER, rgb=image.ndim == 3, contrast_limits=(0.0, 1.0))
        self.viewer.layers[REFOCUSED_LAYER].metadata["alpha"] = float(self.alpha.value)

    def curve(self, value=None) -> None:
        """Tenengrad of the last drawn rectangle over the slider's α range, with its best α."""
        from napari.layers import Shapes

        shapes = [lay for lay in self.viewer.layers if isinstance(lay, Shapes) and len(lay.data)]
        box = rectangle_box(shapes[-1] if shapes else None)
        grid = np.round(np.arange(self.alpha.min, self.alpha.max + 1e-9, 0.1), 10)
        _, values, best = rectangle_curve(self.viewer.layers[self.source.value], box, grid)
        self.result.value = f"best α = {best:.3f}" if best is not None else "sharpest at the end of the α range"
        _plot(grid, values, best)


def _plot(alphas, values, best) -> None:
    """Show the curve in a matplotlib window (Agg backends draw nothing)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4, 2.5))
    ax.plot(alphas, values, "o-", ms=3)
    if best is not None:
        ax.axvline(best, color="C3", ls="--")
    ax.set_xlabel("α")
    ax.set_ylabel("Tenengrad")
    fig.tight_layout()
    plt.show(block=False)
