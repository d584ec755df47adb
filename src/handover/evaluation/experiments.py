"""``rosrun handover experiments``: the threshold sweep (thesis 3.6) and experiments 1-3 (4.2) as one command.

For every combination asked for, it makes the bag if it is missing (``make_scene_bag``, cached
under ``evaluation.bag_dir``), runs it through the graph in a fresh process
(``python -m handover.ros.tools.run``, one rospy node per process), keeps one RunRecord per run under
``evaluation.run_dir`` (runs already recorded are skipped, so a stopped suite resumes) and then
writes ``experiments.json``, ``experiments.md`` and the plots under ``--out``. The runs
themselves are the only part that needs ROS, and they are subprocesses: this module is ROS-free.

Which bags and which FSM mode each experiment uses is in ``evaluation.experiments``:
exp1 = fluid bags in grasp mode (the thesis measured total time to the grasp), exp2 = rest15
and exp3 = rest10 in keep_reaching mode (4.2.2: "the event triggering the robot to grasp ...
was disabled"), exp4 = rest5 in keep_reaching mode (shorter rests than the thesis's, a harder test); the sweep =
fluid bags, reactive strategy, no occlusion, each reactive_thr of ``evaluation.thresholds``.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import subprocess
import sys
import time
from pathlib import Path

from handover import config as config_mod
from handover.config import Config, package_dir
from handover.evaluation.metrics import Cell, RunMetrics, evaluate
from handover.evaluation.plots import plot_experiment, plot_run
from handover.evaluation.record import RunRecord
from handover.evaluation.report import write_report
from handover.evaluation.safety import SafetyJudge
from handover.evaluation.variant import PROFILES, STRATEGIES, Variant
from handover.scene import OBJECTS, SCENE_TRAJECTORIES, TRAJECTORIES, HandPath

EXPERIMENTS = ("sweep", "exp1", "exp2", "exp3", "exp4")


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of the suite: an experiment's bag with one variant of the graph."""

    exp: str
    trajectory: str
    obj: str
    scene: str
    variant: Variant

    @property
    def name(self) -> str:
        return f"{self.exp}_{self.trajectory}_{self.obj}_{self.variant.name}"

    def bag(self, bag_dir: Path, seed: int) -> Path:
        return bag_dir / f"{self.trajectory}_{self.obj}_{self.scene}_s{seed}.bag"


def _resolve(path: str | Path) -> Path:
    path = Path(path)
    return path if path.is_absolute() else package_dir() / path


def plan(
    cfg: Config,
    exps: list[str],
    occlusion: str,
    strategy: str,
    profile: str,
    rate: float,
    trajectories: tuple[str, ...] = TRAJECTORIES,
    objects: tuple[str, ...] = OBJECTS,
    predict: str = "no",
) -> list[RunSpec]:
    """Every run asked for, in the order they are made: experiment, bag, variant. ``predict``
    (no, yes, both) applies to the reactive strategy only (the baseline of the thesis has none),
    and brings the clear view with it."""
    occ = {"no": (False,), "yes": (True,), "both": (False, True)}[occlusion]
    predicts = {"no": (False,), "yes": (True,), "both": (False, True)}[predict]
    strategies = {"both": STRATEGIES}.get(strategy, (strategy,))
    pairs = [(s, p) for s in strategies for p in (predicts if s == "reactive" else (False,))]
    runs = []
    for exp in exps:
        e = getattr(cfg.evaluation.experiments, exp)
        if exp == "sweep":
            variants = [
                Variant(strategy="reactive", mode=e.mode, profile=profile, rate=rate, clear_view=True, reactive_thr=thr)
                for thr in cfg.evaluation.thresholds
            ]
        else:
            # the clear view as reactive.launch has it: the reactive strategy's, not the thesis's baseline
            variants = [
                Variant(
                    strategy=s,
                    occlusion=o,
                    mode=e.mode,
                    profile=profile,
                    rate=rate,
                    predict=p,
                    clear_view=s == "reactive",
                )
                for o, (s, p) in itertools.product(occ, pairs)
            ]
        for trajectory, obj in itertools.product(trajectories, objects):
            runs += [RunSpec(exp, trajectory, obj, e.scene, v) for v in variants]
    return runs


def _make_bag(spec: RunSpec, path: Path, seed: int) -> None:
    if path.exists():
        return
    print(f"experiments: making {path.name}", flush=True)
    subprocess.run(
        [
            "rosrun",
            "handover",
            "make_scene_bag",
            "--trajectory",
            spec.trajectory,
            "--object",
            spec.obj,
            "--profile",
            spec.scene,
            "--seed",
            str(seed),
            "-o",
            str(path),
        ],
        check=True,
    )


def _run(spec: RunSpec, bag: Path, record: Path, timeout: float) -> int:
    cmd = [
        sys.executable,
        "-m",
        "handover.ros.tools.run",
        str(bag),
        "-o",
        str(record),
        "--log",
        str(record.with_suffix(".log")),
        *spec.variant.to_argv(),
    ]
    try:
        return subprocess.run(cmd, timeout=timeout).returncode
    except subprocess.TimeoutExpired:
        return -1


def run_all(cfg: Config, runs: list[RunSpec], bag_dir: Path, run_dir: Path, limit: int | None) -> None:
    """Make and run what is not recorded yet (at most ``limit`` runs), printing progress."""
    ev = cfg.evaluation
    todo = [r for r in runs if not (run_dir / f"{r.name}.json").exists()]
    if limit is not None:
        todo = todo[:limit]
    print(
        f"experiments: {len(runs)} runs asked for, {len(runs) - len(todo)} already recorded... {len(todo)} to run",
        flush=True,
    )
    run_dir.mkdir(parents=True, exist_ok=True)
    began = time.monotonic()
    for k, spec in enumerate(todo, 1):
        bag = spec.bag(bag_dir, ev.bag_seed)
        _make_bag(spec, bag, ev.bag_seed)
        started = time.monotonic()
        playing = HandPath(cfg.scene, spec.trajectory, spec.scene).duration / spec.variant.rate
        timeout = 2 * ev.startup_timeout + ev.run_timeout_factor * playing  # backstop to run_bag's own
        code = _run(spec, bag, run_dir / f"{spec.name}.json", timeout)
        took = time.monotonic() - started
        left = (time.monotonic() - began) / k * (len(todo) - k)
        record = run_dir / f"{spec.name}.json"
        status = f"ended {RunRecord.load(record).meta.ended}" if code == 0 and record.exists() else "FAILED"
        status += f" (log: {spec.name}.log)"
        print(
            f"experiments: [{k}/{len(todo)}] {spec.name}: {status} in {took:.0f} s, about {left / 60:.0f} min left",
            flush=True,
        )


def cells(cfg: Config, records: list[tuple[RunSpec, RunRecord]]) -> list[Cell]:
    """One cell per (experiment, variant): counts, timing and safety figures."""
    judge = SafetyJudge(cfg)
    groups: dict[tuple[str, Variant], list[tuple[str, RunMetrics]]] = {}
    for s, record in records:
        metrics = evaluate(record, cfg.evaluation, judge)
        groups.setdefault((s.exp, s.variant), []).append((f"{s.trajectory}-{s.obj}", metrics))
    out = [
        Cell.of(exp, v, runs, getattr(cfg.evaluation.experiments, exp).mode == "grasp")
        for (exp, v), runs in groups.items()
    ]
    return sorted(
        out,
        key=lambda c: (
            c.exp,
            c.variant.occlusion,
            c.variant.strategy != "reactive",
            c.variant.predict,
            c.variant.reactive_thr or 0,
        ),
    )


def plot_experiments(table: list[Cell], folder: Path, config: Config) -> None:
    """``<exp>.png`` in ``folder`` for every experiment of ``table``: its variants side by side."""
    for exp in sorted({c.exp for c in table}):
        plot_experiment([c for c in table if c.exp == exp], folder / f"{exp}.png", config)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="experiments", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--exp",
        nargs="+",
        default=["1", "2", "3"],
        help="experiments: 1 2 3 4 (rest5 bags) and/or sweep (threshold tuning, tables 3.1-3.3)",
    )
    p.add_argument(
        "--occlusion",
        choices=("no", "yes", "both"),
        default="both",
        help="perceive on the colour image with the arm drawn in",
    )
    p.add_argument("--strategy", choices=(*STRATEGIES, "both"), default="both", help="the motion strategies to run")
    p.add_argument("--profile", choices=PROFILES, default="thesis", help="velocity profile of config motion.profiles")
    p.add_argument(
        "--predict",
        choices=("no", "yes", "both"),
        default="no",
        help="the reactive strategy's hand-motion prediction, with the clear view",
    )
    p.add_argument("--rate", type=float, default=1.0, help="bag playback rate (real time by default)")
    p.add_argument(
        "--trajectories",
        nargs="+",
        choices=SCENE_TRAJECTORIES,
        default=list(TRAJECTORIES),
        help="the hand paths of the bags: the thesis's N Z C (the default), L the lunge toward the arm",
    )
    p.add_argument("--objects", nargs="+", choices=OBJECTS, default=list(OBJECTS), help="the objects of the bags")
    p.add_argument("--bags", type=Path, help="bag folder (default: evaluation.bag_dir)")
    p.add_argument("--runs", type=Path, help="run-record folder (default: evaluation.run_dir)")
    p.add_argument("--limit", type=int, help="run at most this many new runs, then report")
    p.add_argument("--report-only", action="store_true", help="write the report from the records there are")
    p.add_argument(
        "--plots-only",
        action="store_true",
        help="draw the per-experiment figures from the cells of --out's experiments.json (no run records needed)",
    )
    p.add_argument("--out", type=Path, help="report folder (default: evaluation.results_dir)")
    p.add_argument("--config", type=Path, help="parameter file (default: the package's)")
    return p


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    cfg = config_mod.load(a.config)
    ev = cfg.evaluation
    exps = [e if e == "sweep" else f"exp{e.removeprefix('exp')}" for e in a.exp]
    if any(e not in EXPERIMENTS for e in exps):
        _parser().error(f"--exp takes 1 2 3 4 sweep, not {a.exp}")
    bag_dir, run_dir = _resolve(a.bags or ev.bag_dir), _resolve(a.runs or ev.run_dir)
    out = _resolve(a.out or ev.results_dir)
    runs = plan(
        cfg, exps, a.occlusion, a.strategy, a.profile, a.rate, tuple(a.trajectories), tuple(a.objects), a.predict
    )
    if a.plots_only:
        data = json.loads((out / "experiments.json").read_text(encoding="utf-8"))
        plot_experiments([Cell.from_dict(c) for c in data["cells"]], out / "plots", cfg)
        print(f"experiments: figures of {out / 'experiments.json'} in {out / 'plots'}", flush=True)
        return 0
    if not a.report_only:
        run_all(cfg, runs, bag_dir, run_dir, a.limit)
    records = [(s, RunRecord.load(run_dir / f"{s.name}.json")) for s in runs if (run_dir / f"{s.name}.json").exists()]
    if not records:
        print("experiments: no run recorded yet, no report", flush=True)
        return 1
    table = cells(cfg, records)
    out.mkdir(parents=True, exist_ok=True)
    cells_json = [dataclasses.asdict(c) for c in table]
    (out / "experiments.json").write_text(json.dumps({"cells": cells_json}, indent=1) + "\n", encoding="utf-8")
    plots = out / "plots"
    for spec, record in records:
        plot_run(record, plots / f"{spec.name}.png", cfg)
    plot_experiments(table, plots, cfg)
    write_report(out / "experiments.md", table, records, cfg, " ".join(sys.argv[1:] if argv is None else argv))
    print(f"experiments: {len(records)} runs in {out / 'experiments.json'}, {out / 'experiments.md'}", flush=True)
    return 0
