"""Recipe ``decode``: a capture → its light field → every view, refocused images, GIFs, ROI α.

The pipeline it builds (node names are what ``lfgraph decode`` reports and the YAML shows):

* a raw lenslet capture (the reader outputs ``raw``): ``grid`` (``lenslet-grid``, from the
  white image when there is one) → ``decode`` (``lenslet-decode``); a decoded capture (``lf``)
  is used as it is;
* ``views`` (``export-views``): every view, PNG or TIFF;
* ``stack`` (``focal-stack``) at the α asked for (a list, a ``{start, stop, step}`` range, or
  :data:`SWEEP` for ``sweep``), with ``refocused`` (``export-png``) one PNG per α;
* ``gif`` (``export-gif``): ``refocus_sweep.gif`` over the stack when it is a range (else over a
  ``sweep`` node at :data:`SWEEP`) and ``wiggle.gif`` over the views;
* with ``depth`` (``--depth``): ``depth`` (``depth-map``): the per-pixel α map, over the stack
  when it is a range, else over a ``depth_stack`` at :data:`DEPTH_ALPHA`;
* with ROIs: ``search`` (``alpha-search``) → ``rois`` (``export-png``, the image refocused at each
  ROI's α) and ``plot`` (``plot-sharpness``).
"""

from __future__ import annotations

from lfgraph.plugins.recipes import Recipe, RecipeOptions

#: α of ``--refocus sweep`` (and of the sweep GIF without ``--refocus``): −2 : 0.2 : 2, 21 frames.
SWEEP = {"start": -2.0, "stop": 2.0, "step": 0.2}
#: α grid of the depth map's focal stack when ``--refocus`` gives none: −2 : 0.1 : 2.
DEPTH_ALPHA = {"start": -2.0, "stop": 2.0, "step": 0.1}


class DecodeRecipe(Recipe):
    id = "decode"
    description = "capture → light field → views (PNG/TIFF), refocused images, refocus-sweep and wiggle GIFs, ROI α"

    def stages(self, *, source_outputs, options: RecipeOptions) -> dict[str, dict]:
        stages: dict[str, dict] = {}
        if "lf" in source_outputs:
            lf = "source"
        elif "raw" in source_outputs:
            stages["grid"] = {"plugin": "lenslet-grid", "inputs": {"raw": "source"}}
            stages["decode"] = {"plugin": "lenslet-decode", "inputs": {"raw": "source", "grid": "grid"}}
            lf = "decode"
        else:
            raise ValueError(f"the reader gives neither a light field 'lf' nor a raw lenslet image 'raw' "
                             f"(outputs {sorted(source_outputs)})")
        if options.views:
            stages["views"] = {"plugin": "export-views", "inputs": {"lf": lf}, "params": {"format": options.views}}
        refocus = options.refocus
        if refocus is not None:
            alpha = dict(SWEEP) if refocus == "sweep" else dict(refocus) if isinstance(refocus, dict) else \
                [float(a) for a in refocus]
            stages["stack"] = {"plugin": "focal-stack", "inputs": {"lf": lf}, "params": {"alpha": alpha}}
            stages["refocused"] = {"plugin": "export-png", "inputs": {"images": "stack"},
                                   "params": {"variables": ["focal_stack"]}}
        if options.gif:
            sweep = "stack"
            if refocus is None or isinstance(refocus, (list, tuple)):  # a few α are no sweep: make one
                sweep = "sweep"
                stages["sweep"] = {"plugin": "focal-stack", "inputs": {"lf": lf}, "params": {"alpha": dict(SWEEP)}}
            stages["gif"] = {"plugin": "export-gif", "inputs": {"stack": sweep, "lf": lf}}
        if options.extra.get("depth"):
            over = "stack"
            if not isinstance(refocus, dict) and refocus != "sweep":  # a depth map needs a range of α
                over = "depth_stack"
                stages[over] = {"plugin": "focal-stack", "inputs": {"lf": lf}, "params": {"alpha": dict(DEPTH_ALPHA)}}
            stages["depth"] = {"plugin": "depth-map", "inputs": {"lf": lf, "stack": over}}
        if options.rois:
            stages["search"] = {"plugin": "alpha-search", "inputs": {"lf": lf}}
            stages["rois"] = {"plugin": "export-png", "inputs": {"images": "search"},
                              "params": {"variables": ["refocused"]}}
            stages["plot"] = {"plugin": "plot-sharpness", "inputs": {"search": "search"}}
        return stages
