"""Text out of runs: the one-run summary (``make demo``) and the experiments' Markdown report."""

from __future__ import annotations

import datetime
import statistics
from pathlib import Path

from handover.config import Config, EvaluationConfig
from handover.evaluation import metrics as metrics_mod
from handover.evaluation import safety, thesis
from handover.evaluation.metrics import BagResult, Cell, RunMetrics, evaluate, mean, median, p95
from handover.evaluation.record import RunRecord
from handover.evaluation.variant import Variant
from handover.scene import OBJECTS, SCENE_TRAJECTORIES


def _seconds(values: list[float]) -> str:
    if not values:
        return "none"
    if len(values) == 1:
        return f"{values[0]:.3f} s"
    return f"mean {mean(values):.3f} s, median {median(values):.3f} s, p95 {p95(values):.3f} s (n={len(values)})"


def _visit_lines(metrics: RunMetrics, t0: float) -> list[str]:
    """One line per visit, times from the bag's start."""
    lines = []
    for v in metrics.visits:
        reaction = "" if v.reaction is None else f", reaction {v.reaction:.2f} s"
        f = v.safety
        peak = "-" if f is None or f.peak_tool_speed is None else f"{f.peak_tool_speed:.3f} m/s"
        figures = (
            ""
            if f is None
            else f"; separation {f.min_separation:.3f} m, tool in the zone {peak}, "
            f"stop {f.protective_stop:.1f} s, contacts {f.contacts}"
        )
        lines.append(
            f"  {v.visit.index}. mark {v.visit.mark} {v.visit.start - t0:.1f}-{v.visit.end - t0:.1f} s: "
            f"{'observed' if v.observed else 'NOT observed'}, {'reached' if v.reached else 'NOT reached'}"
            f"{' (target_reached sent)' if v.reached_event else ''}{reaction}{figures}"
        )
    return lines


def _safety_line(metrics: RunMetrics, grasp: bool) -> str:
    f = metrics.safety
    if f is None:
        return "  safety: not measured (no joints recorded, or the bag's truth has no 3D hand)"
    peak = "never in the zone" if f.peak_tool_speed is None else f"{f.peak_tool_speed:.3f} m/s"
    outcomes = ", ".join(f"{o.value.replace('_', ' ')} {metrics.outcomes(o)}" for o in safety.Outcome)
    return (
        f"  safety (vs the ground-truth hand): min separation {f.min_separation:.3f} m ({f.nearest_link}), "
        f"peak tool speed in the zone {peak}, protective stop {f.protective_stop:.1f} s, hand contacts "
        f"{f.contacts}" + (f"; handovers: {outcomes}" if grasp else "")
    )


def summarise(record: RunRecord, cfg: EvaluationConfig, judge: safety.SafetyJudge | None = None) -> str:
    """What the run did, for a person: states visited, poses observed/reached, the timing figures,
    and with ``judge`` the safety figures."""
    m, v = record.meta, record.meta.variant
    metrics = evaluate(record, cfg, judge)
    states: list[str] = []
    for state in record.states:
        if not states or states[-1] != state.name:
            states.append(state.name)
    n = len(metrics.visits)
    lines = [
        f"run: {m.bag} ({m.trajectory}-{m.obj}, {m.scene}), strategy {v.strategy}, "
        f"occlusion {'on' if v.occlusion else 'off'}, mode {v.mode}, profile {v.profile}, rate {v.rate}",
        f"  played {m.bag_end - m.bag_start:.1f} s of bag in {m.wall_seconds:.1f} s ({m.ended}, load {m.load:.2f})",
        "  states: " + (" -> ".join(states) if states else "none"),
        f"  poses observed {metrics.observed}/{n}, reached {metrics.reached}/{n} "
        f"(target_reached sent during {metrics.reached_events}/{n})",
        *_visit_lines(metrics, m.bag_start),
        f"  pose computation (object_seen -> motion_started): {_seconds(metrics.pose_computation)}",
        f"  planning (target -> trajectory): {_seconds(metrics.planning)}",
        f"  time to handover (hand_seen -> fingers closed on the object): {_seconds(metrics.handover)}",
        f"  total (hand_seen -> end): {_seconds(metrics.total)}",
        f"  reaction latency (hand starts to move -> new trajectory): {_seconds(metrics.reactions)}",
        f"  person geometry's age on arrival (camera frame -> /person_geometry): {_seconds(metrics.sensing)}",
        *([_safety_line(metrics, v.mode == "grasp")] if judge is not None else []),
        f"  recorded: {len(record.events)} events, {len(record.commands)} commands ({metrics.stops} stops), "
        f"{len(record.targets)} targets, {len(record.tcp)} TCP samples, {len(record.truth)} truth frames",
    ]
    return "\n".join(lines)


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _bags(cells: list[Cell]) -> list[str]:
    """Bags in the thesis's row order (N, Z, C x marker, jenga, ball; then the lunge) that some cell ran."""
    ran = {r.bag for c in cells for r in c.per_run}
    return [b for b in (f"{t}-{o}" for t in SCENE_TRAJECTORIES for o in OBJECTS) if b in ran]


def _row(cell: Cell | None, bag: str) -> BagResult | None:
    return None if cell is None else next((r for r in cell.per_run if r.bag == bag), None)


# The variants a report compares, in column order: (strategy, predict) -> column name, mark. The
# clear view after reaching is not a column of its own: a run's name says whether it had it.
VARIANTS = {
    ("reactive", False): ("proposed", "o"),
    ("reactive", True): ("proposed + prediction", "P"),
    ("baseline", False): ("baseline", "X"),
}


def _column(v: Variant) -> tuple[str, bool]:
    """The key of VARIANTS a variant's cells go under."""
    return (v.strategy, v.predict)


def _pick(cells: list[Cell], exp: str, occlusion: bool) -> dict[tuple[str, bool], Cell]:
    """The cells of one experiment and occlusion setting by variant, in VARIANTS order."""
    here = {_column(c.variant): c for c in cells if (c.exp, c.variant.occlusion) == (exp, occlusion)}
    return {v: here[v] for v in VARIANTS if v in here}


def _sections(cells: list[Cell]) -> list[tuple[str, bool]]:
    """(experiment, occlusion) pairs that have cells, in order (the sweep has its own section)."""
    return sorted({(c.exp, c.variant.occlusion) for c in cells if c.exp != "sweep"})


def _experiment_section(exp: str, occlusion: bool, cells: list[Cell], variants: list[tuple[str, bool]]) -> list[str]:
    pick = _pick(cells, exp, occlusion)
    if not pick:
        return []
    ours_cells = [pick.get(v) for v in variants]
    names = [VARIANTS[v][0] for v in variants]
    counts = next(iter(pick.values())).counts
    miss = "not observed" if counts == "observed" else "missed"
    tables = thesis.EXPERIMENT_TABLES.get((exp, occlusion), (None,) * 4)  # exp4 (rest5): no thesis figure
    bags = _bags(list(pick.values()))
    title = f"### {exp}{', with occlusion' if occlusion else ', no occlusion'}"
    out = [title, ""]
    figures = [
        ("pose computation time [s]", "pose_computation", tables[0]),
        ("planning time [s]", "planning", tables[1]),
        ("total time [s]", "total", tables[2]),
        ("time to handover (hand_seen -> fingers closed) [s]", "handover", None),
        ("reaction latency [s]", "reaction", None),
        (f"{miss} positions (of 4)", "missed", tables[3]),
    ]
    for caption, key, table in figures:
        ref = thesis.TABLES.get(table or "", {})
        out += [
            f"{caption}" + (f" (thesis table {table} beside ours)" if ref else " (no thesis figure)"),
            "",
            "| Trajectory | Object | " + " | ".join(names) + " | thesis proposed | thesis baseline |",
            "|---" * (4 + len(names)) + "|",
        ]
        sums: list[list[float]] = [[] for _ in range(len(names) + 2)]
        for bag in bags:
            ours = []
            for cell in ours_cells:
                row = _row(cell, bag)
                value = None if row is None else (len(row.missed_positions) if key == "missed" else getattr(row, key))
                ours.append(value)
            theirs = list(ref.get(bag, (None, None)))
            for k, v in enumerate(ours + theirs):
                if v is not None:
                    sums[k].append(v)
            digits = 0 if key == "missed" else 3
            traj, obj = bag.split("-")
            out.append(f"| {traj} | {obj} | " + " | ".join(_fmt(v, digits) for v in ours + theirs) + " |")
        if key == "missed":
            out.append("| total | | " + " | ".join(f"{sum(s):.0f} of {4 * len(s)}" if s else "-" for s in sums) + " |")
        else:
            out.append("| mean | | " + " | ".join(_fmt(statistics.fmean(s) if s else None) for s in sums) + " |")
        out.append("")
    legend = ", ".join(f"{VARIANTS[v][1]} = {VARIANTS[v][0]}" for v in variants)
    out += [
        f"positions {miss} ({legend}; 1-4 in time order)",
        "",
        "| Position | " + " | ".join(bags) + " |",
        "|---" * (len(bags) + 1) + "|",
    ]
    for position in range(1, 5):
        marks = []
        for bag in bags:
            mark = "".join(
                sym
                for cell, sym in zip(ours_cells, (VARIANTS[v][1] for v in variants), strict=True)
                if (row := _row(cell, bag)) is not None and position in row.missed_positions
            )
            marks.append(mark)
        out.append(f"| {position} | " + " | ".join(marks) + " |")
    return [*out, "", *_safety_section(pick, bags)]


SAFETY_HEAD = (
    "min separation [m] | peak tool speed in zone [m/s] | protective stop [s] | hand contacts | "
    "handovers: success / hand contact / timeout / failed grasp"
)


def _safety(row: Cell | BagResult) -> str:
    """The safety columns of a cell or a run; '-' where not measured."""
    outcomes = [row.success, row.hand_contact, row.timeout, row.failed_grasp]
    counts = "-" if None in outcomes else " / ".join(map(str, outcomes))
    contacts = "-" if row.contacts is None else str(row.contacts)
    return (
        f"{_fmt(row.min_separation)} | {_fmt(row.peak_tool_speed)} | {_fmt(row.protective_stop, 1)} | "
        f"{contacts} | {counts}"
    )


def _safety_summary(cells: list[Cell], variants: list[tuple[str, bool]]) -> list[str]:
    """Per experiment and variant: marks reached beside the safety figures."""
    lines = [
        "## Safety next to the person, beside the poses reached (handover.evaluation.safety)",
        "",
        f"| experiment | occlusion | variant | poses reached | {SAFETY_HEAD} |",
        "|---" * 9 + "|",
    ]
    for exp, occlusion in _sections(cells):
        pick = _pick(cells, exp, occlusion)
        for v in variants:
            if v in pick:
                c = pick[v]
                yes = "yes" if occlusion else "no"
                lines.append(f"| {exp} | {yes} | {VARIANTS[v][0]} | {c.reached}/{c.total} | {_safety(c)} |")
    return lines + [
        "",
        "Over the runs of a cell: the smallest separation, the highest tool speed, the totals of the "
        "rest; outcomes in grasp mode only; '-' where the runs were recorded without the joints or "
        "on bags without the 3D hand.",
        "",
    ]


def _safety_section(pick: dict[tuple[str, bool], Cell], bags: list[str]) -> list[str]:
    out = ["safety per run (handover.evaluation.safety)", "", f"| Trajectory | Object | variant | {SAFETY_HEAD} |"]
    out.append("|---" * 8 + "|")
    for bag in bags:
        traj, obj = bag.split("-")
        for v, cell in pick.items():
            if (row := _row(cell, bag)) is not None:
                out.append(f"| {traj} | {obj} | {VARIANTS[v][0]} | {_safety(row)} |")
    return [*out, ""]


def _sweep_section(cells: list[Cell]) -> list[str]:
    sweep = {c.variant.reactive_thr: c for c in cells if c.exp == "sweep"}
    if not sweep:
        return []
    thresholds = sorted(sweep)
    bags = _bags(list(sweep.values()))
    out = ["## Threshold sweep (thesis 3.6, tables 3.1-3.3): reactive strategy, fluid bags, no occlusion", ""]
    for table, key in zip(thesis.SWEEP_TABLES, ("pose_computation", "planning", "total"), strict=True):
        ref = thesis.TABLES[table]
        head = " | ".join(f"{t * 100:g} cm" for t in thresholds)
        theirs = " | ".join(f"thesis {t * 100:g} cm" for t in thesis.SWEEP_THRESHOLDS)
        out += [
            f"{thesis.CAPTIONS[table]}: ours, then thesis table {table}",
            "",
            f"| Trajectory | Object | {head} | {theirs} |",
            "|---" * (2 + len(thresholds) + len(thesis.SWEEP_THRESHOLDS)) + "|",
        ]
        for bag in bags:
            ours = [_row(sweep[t], bag) for t in thresholds]
            traj, obj = bag.split("-")
            out.append(
                f"| {traj} | {obj} | "
                + " | ".join(_fmt(None if r is None else getattr(r, key)) for r in ours)
                + " | "
                + " | ".join(_fmt(v) for v in ref.get(bag, ()))
                + " |"
            )
        out.append("")
    return out


def _summary(cells: list[Cell], variants: list[tuple], names: list[str]) -> list[str]:
    """The goal table: marks reached per variant beside the thesis's, with the timing means."""
    lines = [
        "## Poses reached (exp1: observed) out of the poses visited, beside the thesis (SPEC 9)",
        "",
        "| experiment | occlusion | " + " | ".join(f"{n} (ours)" for n in names) + " | thesis proposed | "
        "thesis baseline | pose comp. [s] ours | planning [s] ours | total [s] ours | to handover [s] ours | "
        "reaction [s] ours |",
        "|---" * (9 + len(names)) + "|",
    ]
    for exp, occlusion in _sections(cells):
        pick = _pick(cells, exp, occlusion)
        ours = [f"{pick[v].reached}/{pick[v].total}" if v in pick else "-" for v in variants]
        times = [
            " / ".join(_fmt(getattr(pick[v], k)) for v in variants if v in pick)
            for k in ("pose_computation", "planning", "total_time", "handover_time", "reaction")
        ]
        theirs = ["- (not in the thesis)", "-"]
        ref = thesis.TABLES[thesis.EXPERIMENT_TABLES[(exp, occlusion)][3]] if (exp, occlusion) in thesis.TOTALS else {}
        bags = [b for b in _bags(list(pick.values())) if b in ref]  # the lunge is not the thesis's
        if bags:
            n = 4 * len(bags)
            here = [n - sum(ref[b][k] for b in bags) for k in (0, 1)]
            totals = thesis.TOTALS[exp, occlusion]
            theirs = [f"{totals[0]}/36 ({here[0]:.0f}/{n} on these bags)", f"{totals[1]}/36 ({here[1]:.0f}/{n})"]
        lines.append(
            f"| {exp} | {'yes' if occlusion else 'no'} | {' | '.join(ours)} | {' | '.join(theirs)} | "
            + " | ".join(times)
            + " |"
        )
    spread = [
        "Reaction latency (hand starts to move -> new trajectory), time to handover (hand_seen ->",
        "fingers closed) and the person's geometry's age on arrival (camera frame -> /person_geometry",
        "at the recorder, a subscriber beside panda_motion: the sensing part of the monitor's T_r,",
        "`safety.separation.reaction_time` with the motion tick and the command lead), median and",
        "p95 over every figure of every run of the cell:",
        "",
        "| experiment | occlusion | variant | reaction median [s] | reaction p95 [s] | to handover median [s] "
        "| sensing median [s] | sensing p95 [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for exp, occlusion in _sections(cells):
        pick = _pick(cells, exp, occlusion)
        for v, name in zip(variants, names, strict=True):
            if v in pick:
                c = pick[v]
                figures = (c.reaction_median, c.reaction_p95, c.handover_median, c.sensing_median, c.sensing_p95)
                spread.append(
                    f"| {exp} | {'yes' if occlusion else 'no'} | {name} | " + " | ".join(map(_fmt, figures)) + " |"
                )
    return lines + [
        "",
        f"Timing columns: {' / '.join(names)} means over every figure of every run of the cell.",
        "",
        *spread,
        "",
    ]


def write_report(path: Path, cells: list[Cell], records: list, cfg: Config, command: str) -> None:
    """experiments.md: the goal cells beside the thesis's, the definitions, the per-bag tables, the plots."""
    metas = [r.meta for _, r in records]
    rates = sorted({m.variant.rate for m in metas})
    profiles = sorted({m.variant.profile for m in metas})
    loads = [m.load for m in metas]
    played = [m.bag_end - m.bag_start for m in metas]
    walls = [m.wall_seconds for m in metas]
    variants = [v for v in VARIANTS if any(_column(c.variant) == v for c in cells if c.exp != "sweep")]
    names = [VARIANTS[v][0] for v in variants]
    predict = "on in the 'proposed + prediction' columns, off elsewhere" if ("reactive", True) in variants else "off"
    viewed = [
        n
        for v, n in zip(variants, names, strict=True)
        if any(m.variant.clear_view for m in metas if _column(m.variant) == v)
    ]
    clear_view = f"in the {', '.join(repr(n) for n in viewed)} columns" if viewed else "nowhere"
    lines = [
        "# Thesis experiments: results",
        "",
        f"Made by `rosrun handover experiments {command}` on {datetime.date.today().isoformat()}: "
        f"{len(records)} runs, playback rate {', '.join(f'{r:g}' for r in rates)}, velocity profile "
        f"{', '.join(profiles)}, hand-motion prediction {predict}, the clear view after reaching (keep_reaching) "
        f"{clear_view}. Runs play on a 2-core machine: "
        f"1-minute load average at the end of a run {min(loads):.1f}-{max(loads):.1f} "
        f"(median {statistics.median(loads):.1f}).",
        f"A run took {statistics.fmean(walls):.0f} s of wall time on average for {statistics.fmean(played):.0f} s "
        f"of bag (start-up, playback, shutdown); runs that did not end with the bag: "
        f"{sum(m.ended != 'bag_end' for m in metas)}.",
        "",
    ]
    if variants:  # experiments 1-4; a sweep alone has only its own tables
        lines += _summary(cells, variants, names) + _safety_summary(cells, variants)
    lines += [
        "## Definitions (handover.evaluation.metrics, fixed)",
        "",
        metrics_mod.__doc__.strip(),
        "",
        "Safety (handover.evaluation.safety):",
        "",
        safety.__doc__.strip(),
        "",
        "Tolerances: "
        + ", ".join(
            f"{k} = {getattr(cfg.evaluation, k)}"
            for k in ("reach_xy", "reach_z_max", "observe_xy", "planning_window", "handover_timeout")
        )
        + " (config "
        "`evaluation`). Experiments: "
        + ", ".join(
            f"{e} = {getattr(cfg.evaluation.experiments, e).scene} bags in "
            f"{getattr(cfg.evaluation.experiments, e).mode} mode"
            for e in ("exp1", "exp2", "exp3")
        )
        + ".",
        "",
        "## Per bag, in the thesis's table shape",
        "",
    ]
    for exp, occlusion in _sections(cells):
        lines += _experiment_section(exp, occlusion, cells, variants)
    lines += _sweep_section(cells)
    plots = sorted(p.name for p in (path.parent / "plots").glob("*.png"))
    figures = [p for p in plots if "_" not in p]  # exp1.png ... sweep.png; a run's name has parts
    lines += [
        "## Plots",
        "",
        "Per experiment (`<exp>.png`): its variants side by side, the visits reached (observed in "
        "exp1), the reaction time and the total or planning time, each run a dot; the sweep against "
        "reactive_thr. Per run: top-down paths of the object (ground truth) and of the gripper TCP, "
        "the marks (green: reached or, in exp1, observed; red: not) and the events where the gripper was.",
        "",
    ]
    lines += [f"![{p}](plots/{p})" for p in figures + [p for p in plots if p not in figures]]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
