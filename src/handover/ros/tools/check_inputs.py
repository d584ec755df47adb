"""check_inputs: what the graph needs before it starts, each missing piece as one line for a user.

    check_inputs [--bag BAG --topics TOPIC...] [--config FILE]

Checks the bag (it exists, rosbag can open it, it holds every topic of ``--topics``), the
MediaPipe HandLandmarker bundle (``perception.hands.model_path``) and the Panda model of
example-robot-data. Every problem is one line on stderr, ``what is wrong: what to do``, and the
exit status is 1; with none it prints ``ok`` and exits 0.

reactive.launch runs it as a ``<param command=...>``: roslaunch runs such commands while it reads
the launch file, so a failure stops roslaunch (exit status 1) before any node starts. A
``required`` node could not do that: roslaunch starts it together with the graph, and after a
required node has died it shuts the graph down and still exits 0.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from handover import config as config_mod
from handover.ros import topics as names

PROG = "check_inputs"
# What the graph reads from a bag (reactive.launch's camera_topics default).
CAMERA_TOPICS = [names.in_bag(t) for t in (names.COLOUR, names.DEPTH, names.DEPTH_INFO, names.TF_STATIC)]


CAMERA_HINT = "record the RealSense driver with align_depth (or name the bag's topics with camera_topics:=...)"


def bag_problem(bag: Path, topics: list[str], hint: str = CAMERA_HINT) -> str | None:
    """Why ``bag`` cannot be played for ``topics`` (None if it can); ``hint`` says what to do
    when topics are missing."""
    import rosbag

    if not bag.is_file():
        return f"the bag {bag} does not exist: pass an existing bag (make one: rosrun handover make_scene_bag -o {bag})"
    try:
        with rosbag.Bag(str(bag)) as b:
            recorded = set(b.get_type_and_topic_info().topics)
    except rosbag.ROSBagUnindexedException:
        return f"the bag {bag} is not indexed (a recording cut short): rosbag reindex {bag}"
    except (OSError, rosbag.ROSBagException) as err:
        return f"the bag {bag} cannot be read ({err}): pass a bag recorded with rosbag record"
    missing = [t for t in topics if t not in recorded]
    if missing:
        return f"the bag {bag} has no {' '.join(missing)}: {hint}"
    return None


def bundle_problem(hands: config_mod.HandsConfig) -> str | None:
    """Why the HandLandmarker bundle cannot be loaded (None if it can)."""
    from handover.perception.hands import model_path

    path = model_path(hands)
    if path.is_file():
        return None
    return (
        f"the MediaPipe hand model {path} is missing: run scripts/setup.sh (it fetches it), "
        f"or set perception.hands.model_path in config/handover.yaml"
    )


def panda_problem() -> str | None:
    """Why the Panda description of example-robot-data cannot be found (None if it can)."""
    import importlib.metadata

    from handover.motion.robot import panda_files

    try:
        files = panda_files()
    except importlib.metadata.PackageNotFoundError:
        return "the Panda model (example-robot-data) is not installed: run scripts/setup.sh"
    except FileNotFoundError as err:
        return f"{err}: reinstall it (scripts/setup.sh)"
    missing = [p for p in (files.urdf, files.collision_urdf, files.srdf) if not p.is_file()]
    if missing:
        return f"the Panda model lacks {missing[0]}: reinstall example-robot-data (scripts/setup.sh)"
    return None


def problems(bag: Path | None, topics: list[str], config: config_mod.Config) -> list[str]:
    """Every input problem of a run on ``bag`` (None: the live camera), one sentence each."""
    found = [bag_problem(bag, topics)] if bag is not None else []
    found += [bundle_problem(config.perception.hands), panda_problem()]
    return [p for p in found if p is not None]


def complain(prog: str, found: list[str]) -> bool:
    """Print every problem as one line ``prog: problem`` on stderr; whether there was any."""
    for problem in found:
        print(f"{prog}: {problem}", file=sys.stderr)
    return bool(found)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--bag", type=Path, help="the bag the graph will play (default: none, the live camera)")
    p.add_argument("--topics", nargs="+", default=[], metavar="TOPIC", help="topics the bag must hold")
    p.add_argument("--config", type=Path, help="parameter file (default: the package's config/handover.yaml)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if complain("handover", problems(args.bag, args.topics, config_mod.load(args.config))):
        return 1
    print("ok")
    return 0
