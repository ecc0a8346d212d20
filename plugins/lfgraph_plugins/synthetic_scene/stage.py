"""Reader ``synthetic-scene``: a deterministic layered light field with known α per object."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from lfgraph import Params, Reader
from lfgraph.model import LF_DIMS
from lfgraph_plugins.synthetic_scene.scene import DEFAULT_BACKGROUND, DEFAULT_OBJECTS, GT_ALPHA_VAR, make_scene


class TextureParams(Params):
    kind: Annotated[Literal["noise", "checker", "flat"], Field(description="band-limited texture kind")] = "noise"
    scale: Annotated[float, Field(gt=0, description="period in pixels (noise ≥ 4.7, checker ≥ 4.8)")] = 6.0
    contrast: Annotated[float, Field(ge=0, le=0.5, description="texture amplitude around the colour")] = 0.3


Color = Annotated[tuple[float, float, float], Field(description="mean RGB in [0, 1]")]


class ObjectParams(Params):
    name: str
    alpha: Annotated[float, Field(description="disparity: the object is sharp at this α")]
    rect: Annotated[tuple[int, int, int, int], Field(description="[y0, y1, x0, x1] in centre-view pixels")]
    texture: TextureParams = TextureParams()
    color: Color | None = None


class BackgroundParams(Params):
    alpha: float = DEFAULT_BACKGROUND["alpha"]
    texture: TextureParams = TextureParams(**DEFAULT_BACKGROUND["texture"])
    color: Color | None = None


def _default_objects() -> list[ObjectParams]:
    return [ObjectParams(**o) for o in DEFAULT_OBJECTS]


class SyntheticSceneParams(Params):
    seed: Annotated[int, Field(ge=0)] = 0
    views: Annotated[int | tuple[int, int], Field(description="n (n×n) or [n_u, n_v]")] = 13
    size: Annotated[tuple[int, int], Field(description="[ny, nx] pixels")] = (160, 240)
    objects: list[ObjectParams] = Field(default_factory=_default_objects)
    background: BackgroundParams = BackgroundParams()
    nearer: Annotated[Literal["larger-alpha", "smaller-alpha"], Field(description="which α occludes")] = "larger-alpha"
    noise: Annotated[float, Field(ge=0, description="Gaussian noise σ")] = 0.0


class SyntheticScene(Reader):
    id = "synthetic-scene"
    version = "1"
    metadata_keys = ()
    description = (
        "Deterministic layered scene (textured planes of known α before a background), rendered "
        "exactly per view; attrs ground_truth.objects[name].alpha and rois[name]."
    )
    Params = SyntheticSceneParams
    outputs = {"lf": LF_DIMS, GT_ALPHA_VAR: ("y", "x")}

    def run(self, inputs, params, ctx):
        views = (params.views, params.views) if isinstance(params.views, int) else params.views
        return make_scene(
            objects=[o.model_dump() for o in params.objects],
            background=params.background.model_dump(),
            seed=params.seed,
            views=views,
            size=params.size,
            nearer=params.nearer,
            noise=params.noise,
        )
