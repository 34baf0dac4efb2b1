"""Typed configuration, its derived quantities, the IWR6843 limits and TI ``.cfg`` files."""
from .derived import Derived, derive, frame_bytes
from .limits import load_limits
from .load import config_from_dict, default_config, load_config
from .schema import C, Config, ConfigError, config_to_dict, dump_config, dumps_config
from .ticfg import RangePhaseComp, parse_cfg, read_cfg, to_cfg_lines, write_cfg
from .validate import validate

__all__ = [
    "C", "Config", "ConfigError", "Derived", "RangePhaseComp", "config_from_dict", "config_to_dict",
    "default_config", "derive", "dump_config", "dumps_config", "frame_bytes", "load_config", "load_limits",
    "parse_cfg", "read_cfg", "to_cfg_lines", "validate", "write_cfg",
]
