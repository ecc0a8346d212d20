"""lfgraph's built-in stages, readers and cameras.

Each subpackage is one ``lfgraph`` entry point (see ``pyproject.toml``): a thin stage module over
a pure numpy kernel module. They register exactly as a third-party plugin would.
"""

# ``ds.lf`` on every xarray dataset once any built-in plugin is loaded (cheap: numpy + xarray only).
from lfgraph_plugins import accessor as _accessor  # noqa: E402,F401
