"""A synthetic layered light-field scene with exact ground truth (α per object, ROIs)."""

from lfgraph import hookimpl
from lfgraph_plugins.synthetic_scene.stage import SyntheticScene


@hookimpl
def lfgraph_register_readers(register):
    register(SyntheticScene)
