"""View selection and pixel cropping; the view-orientation check (stage ``check-orientation`` and
``lfgraph inspect --check`` of a light-field store)."""

from lfgraph import hookimpl
from lfgraph_plugins.views.orientation_stage import CheckOrientation
from lfgraph_plugins.views.stage import SelectViews


@hookimpl
def lfgraph_register_stages(register):
    register(SelectViews)
    register(CheckOrientation)


@hookimpl
def lfgraph_check_store(dataset, store):
    """The view orientation of a store holding a light field (``None`` for any other store)."""
    from lfgraph.hookspecs import StoreCheck
    from lfgraph.model import LF_VAR
    from lfgraph_plugins.views.orientation import check_orientation
    from lfgraph_plugins.views.orientation_stage import FIX

    if LF_VAR not in dataset:
        return None
    try:
        found = check_orientation(dataset)
    except ValueError as exc:
        raise ValueError(f"cannot check the view orientation: {exc}") from None
    return StoreCheck("orientation", found.verdict != "swapped", found.describe(), FIX)


@hookimpl
def lfgraph_store_thumbnail(dataset, store):
    """The centre view of a store holding a light field (``None`` for any other store)."""
    from lfgraph_plugins.views.thumbnail import light_field_thumbnail

    return light_field_thumbnail(dataset)
