"""One typed tree of parameters, loaded from ``config/handover.yaml``.

The YAML file is the single source of every threshold: the dataclasses below carry no
defaults, so a missing key or a misspelt one fails at start-up instead of silently falling
back to a value nobody chose. Nodes get the same tree from the parameter server
(``handover.ros.params``); library code and tests read the file directly.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any

import yaml

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_PATH = PACKAGE_ROOT / "config" / "handover.yaml"


class ConfigError(ValueError):
    """A parameter tree that does not match the schema below."""


@dataclasses.dataclass(frozen=True)
class FsmConfig:
    """State machine variant (SPEC 3)."""

    reaching: bool
    keep_reaching: bool


@dataclasses.dataclass(frozen=True)
class TimerConfig:
    """Retreat timer (Algorithm 7)."""

    retreat_delay: float
    period: float


@dataclasses.dataclass(frozen=True)
class FramesConfig:
    """Frame names and the lab's static transforms (SPEC 7)."""

    base: str
    camera: str
    marker_table: str
    camera_link: str
    marker_table_in_base: tuple[float, ...]
    camera_link_in_marker_table: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class Config:
    """The whole parameter tree; one attribute per top-level YAML section."""

    fsm: FsmConfig
    timer: TimerConfig
    frames: FramesConfig


def _build(cls: type, data: Any, where: str) -> Any:
    """Build dataclass ``cls`` from a mapping, recursing into nested dataclasses."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names
    missing = names - set(data)
    if unknown:
        raise ConfigError(f"{where}: unknown keys {sorted(unknown)}")
    if missing:
        raise ConfigError(f"{where}: missing keys {sorted(missing)}")
    values = {}
    for name in names:
        hint = hints[name]
        value = data[name]
        if dataclasses.is_dataclass(hint):
            value = _build(hint, value, f"{where}.{name}")
        elif typing.get_origin(hint) is tuple and isinstance(value, list):
            value = tuple(value)
        elif hint is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        values[name] = value
    return cls(**values)


def from_dict(data: dict[str, Any]) -> Config:
    """Build the typed tree from a plain mapping (a YAML document or rosparam dict)."""
    return _build(Config, data, "handover")


def load(path: str | Path | None = None) -> Config:
    """Load the YAML file (the package's own by default)."""
    with open(path or DEFAULT_PATH, encoding="utf-8") as stream:
        return from_dict(yaml.safe_load(stream))
