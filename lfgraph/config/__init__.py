"""Config files: YAML with source positions, pipeline and catalog models, error rendering."""

from lfgraph.config.errors import ConfigError, ConfigErrors
from lfgraph.config.yamlpos import PositionedYaml, load_yaml

__all__ = ["ConfigError", "ConfigErrors", "PositionedYaml", "load_yaml"]
