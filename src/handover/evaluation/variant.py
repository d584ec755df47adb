"""Variant: which graph a run plays a bag through, spelled once for every process that needs it.

The experiments runner plans Variants, passes them to the recorder process as command-line
arguments (``to_argv`` there, ``add_arguments`` / ``from_args`` here), the recorder starts
reactive.launch with them (``launch_args``: each field is the launch argument of its name) and
keeps them in its RunRecord (``to_dict`` / ``from_dict``); the report groups and names runs by
them (``name``). The conversions are driven by the fields, so a new field is converted
everywhere or refused (``TypeError``) until its type is handled.
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from typing import Any

STRATEGIES = ("reactive", "baseline")
MODES = ("grasp", "keep_reaching")
PROFILES = ("fast", "thesis")

_DEST = "variant_"  # argparse destination prefix: a tool's own options never collide with a field


def _field(default: Any, help: str, choices: tuple[str, ...] | None = None) -> Any:
    return dataclasses.field(default=default, metadata={"help": help, "choices": choices})


@dataclasses.dataclass(frozen=True)
class Variant:
    """One variant of the graph: reactive.launch's arguments that the experiments vary."""

    strategy: str = _field("reactive", "replan from where the arm is, or home before every replan", STRATEGIES)
    occlusion: bool = _field(False, "draw the arm into the colour image and perceive on that")
    mode: str = _field("grasp", "grasp, or keep_reaching (follow the hand, never grasp)", MODES)
    profile: str = _field("thesis", "velocity profile of config motion.profiles", PROFILES)
    rate: float = _field(1.0, "bag playback rate")
    predict: bool = _field(False, "the pose planner aims at the hand predicted ahead")
    clear_view: bool = _field(False, "after reaching (keep_reaching), the arm waits where the camera sees the hand")
    reactive_thr: float | None = _field(None, "[m] override of perception.target.reactive_thr; none = the config's")

    @property
    def name(self) -> str:
        """The run-name part, e.g. ``reactive_pred_occ_thesis_thr3cm_r1``. ``_pred`` is the
        prediction with the clear view; either alone is ``_pred_nocv`` or ``_cv``. The mode is
        not in it: an experiment fixes the mode, and run names start with the experiment."""
        view = {(True, True): "_pred", (True, False): "_pred_nocv", (False, True): "_cv", (False, False): ""}
        occ = "occ" if self.occlusion else "clear"
        thr = "" if self.reactive_thr is None else f"_thr{self.reactive_thr * 100:g}cm"
        return f"{self.strategy}{view[self.predict, self.clear_view]}_{occ}_{self.profile}{thr}_r{self.rate:g}"

    def to_argv(self) -> list[str]:
        """The command-line arguments ``add_arguments`` reads back into this Variant, every field
        spelled out (an unset threshold is left out: it is the options' default)."""
        argv: list[str] = []
        for f, kind in _fields():
            value = getattr(self, f.name)
            if kind is bool:
                argv.append(_flag(f) if value else _flag(f).replace("--", "--no-", 1))
            elif value is not None:
                argv += [_flag(f), str(value)]
        return argv

    @classmethod
    def add_arguments(
        cls, parser: argparse.ArgumentParser, base: Variant | None = None, names: tuple[str, ...] | None = None
    ) -> None:
        """Add the options of the fields ``names`` (default: all), defaulting to ``base``'s values."""
        base = base or cls()
        for f, kind in _fields(names):
            default = getattr(base, f.name)
            options = {"dest": _DEST + f.name, "default": default, "help": f.metadata["help"]}
            if kind is bool:
                parser.add_argument(_flag(f), action=argparse.BooleanOptionalAction, **options)
            else:
                parser.add_argument(_flag(f), type=kind, choices=f.metadata["choices"], metavar=_metavar(f), **options)

    @classmethod
    def from_args(cls, args: argparse.Namespace, base: Variant | None = None) -> Variant:
        """The Variant of parsed options: ``base`` with the fields ``add_arguments`` added."""
        given = {f.name: getattr(args, _DEST + f.name) for f, _ in _fields() if hasattr(args, _DEST + f.name)}
        return dataclasses.replace(base or cls(), **given)

    def launch_args(self) -> list[str]:
        """``name:=value`` for reactive.launch; an unset threshold is left to the launch's default."""
        out = []
        for f, kind in _fields():
            value = getattr(self, f.name)
            if value is not None:
                out.append(f"{f.name}:={str(value).lower() if kind is bool else value}")
        return out

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Variant:
        """The inverse of ``to_dict``; an unknown key is an error."""
        return cls(**data)


def _flag(f: dataclasses.Field) -> str:
    return "--" + f.name.replace("_", "-")


def _metavar(f: dataclasses.Field) -> str | None:
    return None if f.metadata["choices"] else f.name.upper()


def _fields(names: tuple[str, ...] | None = None) -> list[tuple[dataclasses.Field, type]]:
    """The fields (all, or ``names`` in field order) with the type their values convert with."""
    hints = typing.get_type_hints(Variant)
    out = []
    for f in dataclasses.fields(Variant):
        if names is not None and f.name not in names:
            continue
        kinds = [k for k in typing.get_args(hints[f.name]) or (hints[f.name],) if k is not type(None)]
        if len(kinds) != 1 or kinds[0] not in (bool, str, float):
            raise TypeError(f"Variant.{f.name}: no conversion for {hints[f.name]}")
        out.append((f, kinds[0]))
    return out
