"""RunRecord: what one bag's run through the graph did, in bag time, as plain JSON.

The recorder (``handover.ros.tools.run``) fills it while the bag plays; the metrics, the summary and
the plots read it without ROS. Every time ``t`` is bag (= sim) time in seconds; ``wall`` is the
recorder's monotonic clock, kept where a latency is shorter than the /clock step (planning).

Each series is a list of named rows; in the JSON a row is the list of its fields in the row's
order, so that the file stays compact and readable (``RunRecord`` maps them back to rows):

- ``events``, ``states``: :class:`Stamped`, as they arrived on /event and /state;
- ``commands``: :class:`Command` per controller command;
- ``targets``: :class:`Target` per /pose_target_typed, in panda_link0;
- ``tcp``: :class:`TcpSample`, the gripper TCP (panda_hand_tcp) in panda_link0 from /joint_states;
- ``joints``: :class:`JointSample`, the arm's joint positions and velocities at the same instants;
- ``timing``: the timer node's /handover_timing JSON figures, each with the ``t`` it arrived;
- ``truth``: :class:`TruthFrame` per frame of the bag's /ground_truth;
- ``person``: :class:`PersonArrival` per /person_geometry, when it arrived and its image's stamp.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, NamedTuple

from handover.evaluation.variant import Variant


class Stamped(NamedTuple):
    """A name (an event, a state) and when it arrived."""

    t: float
    name: str


class Command(NamedTuple):
    """A controller command: an empty trajectory (a stop) has 0 points and no goal; otherwise the
    goal is the TCP of the last point (forward kinematics) in panda_link0."""

    t: float
    wall: float
    points: int
    duration: float  # [s] of the trajectory
    gx: float | None = None
    gy: float | None = None
    gz: float | None = None

    @property
    def is_stop(self) -> bool:
        return self.points == 0


class Target(NamedTuple):
    t: float
    wall: float
    x: float
    y: float
    z: float


class TcpSample(NamedTuple):
    t: float
    x: float
    y: float
    z: float


class JointSample(NamedTuple):
    """The arm's seven joint positions [rad] and velocities [rad/s] (ARM_JOINTS order); ``dq`` is
    empty when /joint_states carried no velocities."""

    t: float
    q: list[float]
    dq: list[float]


class TruthFrame(NamedTuple):
    """The ground truth of one frame: the mark the hand rests at (None while it moves between
    marks), the object centre ``o``, the palm centre's velocity ``v`` and the hand's 21
    keypoints (each [x, y, z]) in panda_link0. Bags made before the scene gave the 3D hand have
    no keypoints (and zero velocity): the safety figures are then not measured."""

    t: float
    mark: str | None
    resting: bool
    ox: float
    oy: float
    oz: float
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    keypoints: list[list[float]] = []  # noqa: RUF012 (a NamedTuple default, never mutated)


class PersonArrival(NamedTuple):
    """One /person_geometry as the recorder receives it, a subscriber beside panda_motion's:
    ``t - stamp`` is how old the person's geometry is on arrival (the sensing part of the
    separation monitor's reaction time T_r; a late connection of panda_motion's own is not seen)."""

    t: float
    stamp: float  # [s] the camera frame's stamp


_ROWS: dict[str, type[tuple]] = {
    "events": Stamped,
    "states": Stamped,
    "commands": Command,
    "targets": Target,
    "tcp": TcpSample,
    "joints": JointSample,
    "truth": TruthFrame,
    "person": PersonArrival,
}


@dataclasses.dataclass
class RunMeta:
    """How the run was made: the bag, the graph's variant and the playback."""

    bag: str
    trajectory: str
    obj: str
    scene: str  # the bag's timing profile: fluid | rest15 | rest10 | rest5
    variant: Variant
    bag_start: float = 0.0  # [s] bag time of the first and last message
    bag_end: float = 0.0
    wall_seconds: float = 0.0  # how long the run took
    ended: str = ""  # bag_end | launch_exited | timeout
    load: float = 0.0  # 1-minute load average when the run ended (real-time runs are load-sensitive)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunMeta:
        """The inverse of ``dataclasses.asdict``. A flat meta (the variant's fields beside the
        bag's, the older layout) is read too; its clear view went with its prediction."""
        data = dict(data)
        if "variant" not in data:
            names = [f.name for f in dataclasses.fields(Variant) if f.name in data]
            variant = {name: data.pop(name) for name in names}
            data["variant"] = {"clear_view": variant.get("predict", False), **variant}
        return cls(**{**data, "variant": Variant.from_dict(data["variant"])})


@dataclasses.dataclass
class RunRecord:
    meta: RunMeta
    events: list[Stamped] = dataclasses.field(default_factory=list)
    states: list[Stamped] = dataclasses.field(default_factory=list)
    commands: list[Command] = dataclasses.field(default_factory=list)
    targets: list[Target] = dataclasses.field(default_factory=list)
    tcp: list[TcpSample] = dataclasses.field(default_factory=list)
    joints: list[JointSample] = dataclasses.field(default_factory=list)
    timing: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    truth: list[TruthFrame] = dataclasses.field(default_factory=list)
    person: list[PersonArrival] = dataclasses.field(default_factory=list)

    def __post_init__(self) -> None:
        """Rows given as plain lists (the JSON's) become named rows; a row of the wrong length is
        an error."""
        for series, row in _ROWS.items():
            setattr(self, series, [row(*r) for r in getattr(self, series)])

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunRecord:
        fields = {f.name for f in dataclasses.fields(cls)} - {"meta"}
        return cls(meta=RunMeta.from_dict(data["meta"]), **{k: data.get(k, []) for k in fields})

    def save(self, path: str | Path) -> None:
        """Write through a temporary name: a killed run never leaves a record to resume from."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        part = path.with_name(path.name + ".part")
        part.write_text(json.dumps(self.to_dict()), encoding="utf-8")
        part.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> RunRecord:
        return cls.from_dict(json.loads(Path(path).read_text(encoding="utf-8")))
