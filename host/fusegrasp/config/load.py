"""Configurations as the rest of the code gets them: read, coerced and validated.

:mod:`.schema` defines the sections and reads values into them; :mod:`.validate` checks them. This
module joins the two, so neither imports the other's caller.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from .schema import Config, ConfigError, _from_dict, read_text
from .validate import validate

__all__ = ["config_from_dict", "load_config", "default_config"]


def config_from_dict(data: dict) -> Config:
    """Build and validate a :class:`Config` from nested dicts (missing keys take defaults)."""
    cfg = _from_dict(Config, data)
    validate(cfg)
    return cfg


def load_config(path: str | Path | None = None) -> Config:
    """Read a TOML configuration (None: the defaults). Errors name the file and the key."""
    if path is None:
        return default_config()
    text = read_text(path, "configuration file")
    try:
        data = tomllib.loads(text)
    except ValueError as exc:        # TOMLDecodeError, or an integer beyond Python's digit limit
        raise ConfigError(str(path), f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(str(path), "not valid TOML: arrays or tables nested too deeply") from None
    try:
        return config_from_dict(data)
    except ConfigError as exc:
        raise exc.located(path) from None


def default_config() -> Config:
    cfg = Config()
    validate(cfg)
    return cfg
