"""Recipes: pipeline templates that plugins register, so a command can build a pipeline without
YAML from the user while the engine names no stage.

``lfgraph decode`` asks the registry for the recipe ``decode`` and hands it the reader's declared
outputs and the command-line choices (:class:`RecipeOptions`); the recipe returns the ``stages:``
mapping of an ordinary pipeline. The command writes that pipeline and a catalog of the captures
as YAML, compiles them like any other pipeline and runs them on the engine, so caching,
schedulers and error reporting are those of ``lfgraph run``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping


@dataclass(frozen=True)
class RecipeOptions:
    """What the user asked for on the command line.

    Attributes
    ----------
    views : str
        ``"png"`` (8-bit sRGB) or ``"tiff"`` (16-bit linear) for every view; ``""`` for none.
    refocus : tuple of float, dict, "sweep" or None
        α values to refocus at, a ``{start, stop, step}`` range, ``"sweep"`` for the recipe's own
        sweep, ``None`` for none.
    gif : bool
        Animated GIFs (refocus sweep, circular walk over the views).
    rois : bool
        The captures carry ROIs (``metadata.rois``): search each one's α.
    extra : dict
        Options a recipe defines beyond these (from future command-line flags).
    """

    views: str = "png"
    refocus: tuple[float, ...] | dict | str | None = None
    gif: bool = False
    rois: bool = False
    extra: Mapping[str, Any] = field(default_factory=dict)


class Recipe:
    """Base class of a recipe: a function from a reader's outputs and options to pipeline stages.

    Attributes
    ----------
    id : str
        The name a command asks for (``decode``).
    description : str
        One line for ``lfgraph plugins``.
    """

    id: ClassVar[str] = ""
    version: ClassVar[str] = "1"
    description: ClassVar[str] = ""

    def stages(self, *, source_outputs: Mapping[str, tuple[str, ...]], options: RecipeOptions) -> dict[str, dict]:
        """Return the pipeline's ``stages:`` mapping (``{NAME: {plugin, inputs, params}}``).

        Parameters
        ----------
        source_outputs : mapping
            The reader's declared outputs (variable → dims), e.g. ``{"raw": ("row", "col")}``
            for a raw capture or ``{"lf": LF_DIMS}`` for a decoded one.
        options : RecipeOptions
            The user's choices.
        """
        raise NotImplementedError
