"""Plots of runs and experiments: small PNGs (they are committed under results/).

matplotlib's Figure is used directly, without pyplot, so no display backend is ever chosen.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from handover.config import Config
from handover.evaluation.metrics import evaluate
from handover.evaluation.record import RunRecord
from handover.fsm import Event, parse_event

# events drawn on the gripper path, with their marker
_EVENT_MARKERS = {
    Event.MOTION_STARTED: ("^", "motion_started"),
    Event.HAND_MOVED: ("x", "hand_moved"),
    Event.TARGET_REACHED: ("*", "target_reached"),
    Event.MOVING_AWAY_TO_HOME: ("v", "moving_away_to_home"),
}


def _tcp_at(record: RunRecord, t: float) -> list[float] | None:
    """The recorded TCP sample nearest to t (None if there are none)."""
    if not record.tcp:
        return None
    return min(record.tcp, key=lambda row: abs(row[0] - t))[1:3]


def plot_run(record: RunRecord, path: str | Path, config: Config) -> None:
    """Top-down (panda_link0 x-y) path of the object (ground truth) and of the gripper TCP, the
    marks A-D of the config (green: reached, or observed in grasp mode; red: missed) and the
    events where the gripper was when they came."""
    m = record.meta
    metrics = evaluate(record, config.evaluation)
    fig = Figure(figsize=(5.2, 4.6))
    ax = fig.subplots()
    ax.plot(
        [r[4] for r in record.truth],
        [r[3] for r in record.truth],
        "-",
        color="tab:blue",
        lw=1.2,
        label="object (ground truth)",
    )
    ax.plot(
        [r[2] for r in record.tcp], [r[1] for r in record.tcp], "-", color="tab:orange", lw=1.0, label="gripper TCP"
    )
    grasp = m.mode == "grasp"
    for v in metrics.visits:
        ok = v.observed if grasp else v.reached
        x, y, _ = getattr(config.scene.marks, v.visit.mark)
        ax.plot(y, x, "o", ms=14, mfc="none", mec="tab:green" if ok else "tab:red", mew=2)
        ax.annotate(f"{v.visit.mark}{v.visit.index}", (y, x), xytext=(9, 9), textcoords="offset points")
    for event, (marker, label) in _EVENT_MARKERS.items():
        points = [_tcp_at(record, t) for t, name in record.events if parse_event(name) is event]
        points = [p for p in points if p is not None]
        if points:
            ax.plot([p[1] for p in points], [p[0] for p in points], marker, color="k", ms=6, ls="none", label=label)
    ax.set_xlabel("y in panda_link0 [m]")
    ax.set_ylabel("x in panda_link0 [m]")
    ax.invert_xaxis()  # seen from above with the robot at the bottom: +y to the left
    ax.set_aspect("equal", adjustable="datalim")
    what = "observed" if grasp else "reached"
    count = metrics.observed if grasp else metrics.reached
    ax.set_title(
        f"{m.trajectory}-{m.obj} {m.scene} {m.strategy}{' + prediction' if m.predict else ''}"
        f"{' occluded' if m.occlusion else ''}: "
        f"{count}/{len(metrics.visits)} {what}",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=config.evaluation.plot_dpi)


def plot_cells(cells: list[dict], path: str | Path, config: Config) -> None:
    """Per experiment, poses reached (observed for exp1) by strategy, prediction and occlusion, out of
    the total."""
    cells = [c for c in cells if c["exp"] != "sweep"]
    exps = sorted({c["exp"] for c in cells})
    fig = Figure(figsize=(2.2 + 1.8 * len(exps), 3.4))
    ax = fig.subplots()
    colours = {("reactive", False): "tab:green", ("reactive", True): "tab:blue", ("baseline", False): "tab:red"}
    variants = [
        (strategy, predict, occluded)
        for occluded in (False, True)
        for strategy, predict in colours
        if any((c["strategy"], c["predict"], c["occluded"]) == (strategy, predict, occluded) for c in cells)
    ]
    width = 0.8 / max(len(variants), 1)
    for k, (strategy, predict, occluded) in enumerate(variants):
        look = {
            "color": colours[strategy, predict],
            "alpha": 0.5 if occluded else 1.0,
            "hatch": "//" if occluded else None,
        }
        for i, exp in enumerate(exps):
            key = (exp, strategy, predict, occluded)
            cell = next((c for c in cells if (c["exp"], c["strategy"], c["predict"], c["occluded"]) == key), None)
            if cell is None:
                continue
            x = i + (k - (len(variants) - 1) / 2) * width
            share = cell["reached"] / cell["total"] if cell["total"] else 0.0
            ax.bar(x, share, width, edgecolor="k", lw=0.5, **look)
            ax.text(x, share + 0.02, f"{cell['reached']}/{cell['total']}", ha="center", fontsize=6, rotation=90)
        name = f"{strategy}{' + prediction' if predict else ''}{' occluded' if occluded else ''}"
        ax.bar(0, 0, label=name, **look)
    ax.set_xticks(range(len(exps)), exps)
    ax.set_ylim(0, 1.25)
    ax.set_ylabel("share of poses reached (exp1: observed)")
    ax.legend(fontsize=6, ncol=2, loc="upper center")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=config.evaluation.plot_dpi)
