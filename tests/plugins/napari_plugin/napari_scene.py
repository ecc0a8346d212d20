"""The small synthetic-scene workdir the napari tests read: its catalog args and α grids."""

ALPHA = {"start": -2.0, "stop": 2.0, "step": 0.1}
SEARCH_ALPHA = {"start": -2.0, "stop": 2.0, "step": 0.21}  # the paper's grid
SCENE_ARGS = {"seed": 2, "views": 7, "size": [160, 240]}
