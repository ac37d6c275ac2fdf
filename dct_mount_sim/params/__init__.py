"""Parameters: YAML in ``config/`` loaded into frozen, unit-bearing dataclasses."""

from .loader import ConfigError, available_scenarios, config_dir, load_config, parse_override
from .schema import Config

__all__ = ["Config", "ConfigError", "available_scenarios", "config_dir", "load_config", "parse_override"]
