"""Tables and figures of the paired validation study (data in, files out; no simulation)."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from marsbullet.report import inference
from marsbullet.report.verdicts import Component

BODY_COLOURS = {"grid": "#1f77b4", "physics": "#d62728"}
VERDICT_COLOURS = {
    "holds": "#2ca02c",
    "holds in direction": "#98df8a",
    "weakens": "#ff7f0e",
    "vanishes": "#9467bd",
    "reverses": "#d62728",
    "inconclusive": "#7f7f7f",
}


def write_csv(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        if not rows:
            fh.write("")
            return
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


TERRAIN_COLUMNS = (
    "exchanges",
    "aborted_meetings",
    "moves_per_cell",
    "peak_unique",
    "mean_unique",
    "steps",
    "completed",
)


def terrain_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The terrain-and-communication table: mean (sd) per radios x strategy x robots."""
    head = ["radios", "strategy", "robots", "runs", *TERRAIN_COLUMNS]
    body = [
        [str(r[k]) for k in head[:4]]
        + [f"{r[k]:.3g} ({r[k + '_sd']:.2g})" for k in TERRAIN_COLUMNS]
        for r in rows
    ]
    return markdown_table(
        "### Terrain and communication (physics body): mean (sd) over seeds", head, body
    )


def markdown_table(title: str, head: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    """A titled Markdown table."""
    lines = [title, "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cells) + " |" for cells in body]
    return "\n".join(lines) + "\n"


PAIR_COLUMNS = (
    ("strategy", "strategy"),
    ("robots", "robots"),
    ("seed", "seed"),
    ("grid: end, moves/cell", None),
    ("physics: end", "physics_termination"),
    ("unreachable cells", "unreachable_cells"),
    ("stranded / lost rovers", None),
    ("tipped", "tipped"),
    ("physics moves/cell", "physics_moves_per_cell"),
    ("physics / grid moves", None),
    ("sim time [s]", "sim_time_s"),
    ("wall [s]", "wall_s"),
    ("peak RSS [MB]", "peak_rss_mb"),
)


def pairs_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """Every exploration run on both bodies, side by side (``exploration_pairs.csv``)."""
    if not rows:
        return ""
    body = []
    for r in rows:
        cells = []
        for h, key in PAIR_COLUMNS:
            if h.startswith("grid"):
                cells.append(f"{r['grid_termination']}, {r['grid_moves_per_cell']}")
            elif h.startswith("stranded"):
                cells.append(f"{r['stranded']} / {r['lost']}")
            elif h.startswith("physics / grid"):
                g, p = r["grid_moves_per_cell"], r["physics_moves_per_cell"]
                cells.append(f"{p / g:.2f}" if g else "")
            else:
                cells.append(str(r.get(key, "")))
        body.append(cells)
    title = "### Exploration runs, paired by seed (grid | physics)"
    return markdown_table(title, [h for h, _ in PAIR_COLUMNS], body)


def rovers_markdown(summary: Mapping[str, Any], losses: Sequence[Mapping[str, Any]]) -> str:
    """The rovers behind the exploration runs: driven, lost by cause (each loss a row)."""
    if not summary.get("physics_runs"):
        return ""
    causes = ", ".join(f"{n} {c}" for c, n in summary["lost_by_cause"].items()) or "none"
    ratio = summary["moves_ratio"]
    text = [
        "### Rovers (physics exploration runs)\n",
        f"{summary['rovers']} rovers in {summary['physics_runs']} runs; lost: {causes}; lone "
        f"base-station runs completed: {summary['lone_base_completed']}; physics / grid moves "
        f"per cell over the paired runs: median {ratio['median']} "
        f"(range {ratio['min']}-{ratio['max']})"
        + (
            f"; against the grid's path length (a diagonal move is sqrt 2 cell sizes): "
            f"median {path['median']} (range {path['min']}-{path['max']})"
            if (path := summary.get("moves_ratio_vs_grid_path", {})).get("median") is not None
            else ""
        )
        + ".\n",
    ]
    if losses:
        head = ["strategy", "robots", "seed", "robot", "cause", "manoeuvre", "cell", "hazard"]
        if "sweep" in losses[0]:  # exploration and terrain runs (each run once)
            head = ["sweep", "radios", *head]
        head += ["time"]
        head += ["fault", "peak_tilt_last_10s_deg"]
        if any(str(row.get("dead_end_cells", "")) not in ("", "0") for row in losses):
            head += ["dead_end_cells"]
        body = [[str(row.get(h, "")) for h in head] for row in losses]
        title = "#### Lost rovers" + (" (exploration and terrain runs)" if "sweep" in head else "")
        text.append(markdown_table(title, head, body))
    return "\n".join(text)


def effects_figure(components: Sequence[Component], path: Path, note: str = "") -> None:
    """Per finding (one panel) and component (x), both sides' relative effects (effect / the
    side's own baseline, the scale the verdicts are decided on) with 95 % t intervals, the
    equivalence band +-margin shaded, and each component's verdict above it in its colour."""
    by: dict[str, list[Component]] = {}
    for c in components:
        by.setdefault(c.finding, []).append(c)
    n = len(by)
    if n == 0:
        return
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.4 * cols, 3.3 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    for ax, (finding, cs) in zip(axes.ravel(), by.items(), strict=False):
        margin = cs[0].margin
        ax.axhspan(-margin, margin, color="#dddddd", zorder=0)
        ax.axhline(0.0, color="black", lw=0.8)
        for i, c in enumerate(cs):
            for k, (s, colour) in enumerate(
                ((c.grid, BODY_COLOURS["grid"]), (c.physics, BODY_COLOURS["physics"]))
            ):
                x = i + (k - 0.5) * 0.3
                if not math.isfinite(s.relative):
                    continue
                lo, hi = s.rel_low, s.rel_high
                if math.isfinite(lo) and math.isfinite(hi):
                    ax.errorbar(
                        x, s.relative, yerr=[[s.relative - lo], [hi - s.relative]],
                        fmt="o", color=colour, capsize=3, ms=4,
                    )  # fmt: skip
                else:  # one seed: no interval
                    ax.plot(x, s.relative, "o", mfc="white", color=colour, ms=4)
            ax.annotate(
                f"{c.verdict}\nn={c.n}".replace(" in direction", "\nin direction"),
                (i, 1.0),
                xycoords=("data", "axes fraction"),
                ha="center",
                va="bottom",
                fontsize=7 if len(cs) < 5 else 6,  # five labels side by side must not touch
                color=VERDICT_COLOURS.get(c.verdict, "black"),
            )
        if not any(c.n for c in cs):
            ax.text(0.5, 0.5, "no per-seed data", transform=ax.transAxes, ha="center",
                    va="center", fontsize=9, color="#555555")  # fmt: skip
        ax.set_xticks(range(len(cs)), [c.component.split("=")[-1] for c in cs], fontsize=8)
        ax.set_xlim(-0.6, len(cs) - 0.4)
        kind = cs[0].component.split("=")[0]
        ax.set_xlabel(kind if kind != cs[0].component else "", fontsize=8)
        ax.set_title(f"{finding}", fontsize=9, pad=30)
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(axis="y", alpha=0.3)
    handles = [
        plt.Line2D(
            [],
            [],
            marker="o",
            ls="",
            color=BODY_COLOURS["grid"],
            label="reference: grid body (T1-T3: range-only radios; T4: requests by range)",
        ),
        plt.Line2D(
            [],
            [],
            marker="o",
            ls="",
            color=BODY_COLOURS["physics"],
            label="physics body (T rows: radios needing line of sight)",
        ),
        plt.Rectangle((0, 0), 1, 1, color="#dddddd", label="± margin (equivalent to 0)"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    # a component's verdict is the physics side's; the reference side's own is in the tables
    fig.suptitle(
        "Relative effect (effect / the side's own baseline; > 0 = the paper's direction), "
        "95 % t intervals over paired seeds; verdict (Holm) above each component"
        + (f"\n{note}" if note else ""),
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _num(v: Any, digits: int = 3) -> str:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if not math.isfinite(f):
        return "–"
    return f"{f:,.0f}" if abs(f) >= 10**digits else f"{f:.{digits}g}"  # 13,898, not 1.39e+04


#: Where the grid's many-maps check is: the section of docs/studies/validation.md.
MANY_MAPS_PAGE = "docs/studies/validation.md"
MANY_MAPS_ANCHOR = "one-map-or-many-the-grids-findings-over-20-generated-maps"


def _map_name(spec: str) -> str:
    named = {"rugged": "`rugged` (the canonical 100 x 100 rugged map)", "flat": "`flat`"}
    return named.get(spec, f"`{Path(spec).name}`")


def one_map_note(design: Mapping[str, Any] | None, link: str | None = None) -> str:
    """The one-map limit of every verdict: which map each sweep's seeds ran on (both bodies,
    one map per sweep), and where the grid's findings over many maps are (``link``: a
    Markdown target for it; without one, the page named in words)."""
    d = design or {}
    maps = []
    if d.get("explore_map"):
        maps.append(f"exploration {_map_name(str(d['explore_map']))}")
    if d.get("terrain_map"):
        maps.append(f"terrain {_map_name(str(d['terrain_map']))}")
    anomaly = d.get("anomaly_maps") or {}
    if anomaly:
        maps.append("anomaly " + " and ".join(_map_name(str(v)) for v in anomaly.values()))
    where = f" ({'; '.join(maps)})" if maps else ""
    target = (
        f"[the grid's findings over 20 generated maps]({link})"
        if link
        else f'the grid\'s findings over 20 generated maps: {MANY_MAPS_PAGE}, "One map or many"'
    )
    return (
        f"\n**One map.** The physics body ran every seed of these verdicts on one map per "
        f"sweep{where}, and the grid side on the same one: each physics verdict holds for that "
        f"map alone, not for a site in general. Whether a finding depends on the map: "
        f"{target} (grid only; physics over many maps was not run).\n"
    )


def many_maps_link(out: Path) -> str | None:
    """A relative link from ``out`` to the many-maps section, when ``out`` is inside the
    checkout that holds the page (a committed reference folder); else None."""
    import os

    root = Path(__file__).resolve().parents[2]
    page = root / MANY_MAPS_PAGE
    try:
        inside = Path(out).resolve().is_relative_to(root)
    except OSError:
        return None
    if not (page.is_file() and inside):
        return None
    rel = os.path.relpath(page, Path(out).resolve())
    return f"{Path(rel).as_posix()}#{MANY_MAPS_ANCHOR}"


def findings_markdown(
    findings: Sequence[Mapping[str, Any]],
    old: Mapping[str, str] | None = None,
    post_hoc: bool = False,
    design: Mapping[str, Any] | None = None,
    link: str | None = None,
    earlier: Sequence[tuple[str, Mapping[str, str]]] = (),
) -> str:
    """One row per finding: the plan's verdict (components' common one, or mixed), the
    reference side's own, the runs used, and the verdict of the first rule. ``post_hoc``:
    the runs were made before the plan's version (every verdict labelled so); ``design``,
    ``link``: the one-map note's maps and link (:func:`one_map_note`); ``earlier``: (column
    title, finding -> verdict) of an earlier reference, one column each."""
    old = old or {}
    head = ["finding", "verdict (plan)", "reference alone", "seeds per component", "runs used"]
    head += ["verdict by the first rule"] if old else []
    head += [title for title, _ in earlier]
    body = []
    for f in findings:
        verdict = f"**{f['verdict']}**"
        if not int(f["runs_used"]):  # rule 5 (fewer than 2 seeds), said plainly
            verdict = "no complete pair (inconclusive)"
        if post_hoc:
            verdict += " (post hoc)"
        cells = [
            str(f["finding"]),
            verdict,
            str(f["grid_verdict"]),
            str(f["n_seeds"]),
            f"{f['runs_used']} of {f['runs_design']}",
        ]
        if old:
            cells.append(_old_verdict(old, str(f["finding"])))
        cells += [_old_verdict(verdicts, str(f["finding"])) for _, verdicts in earlier]
        body.append(cells)
    table = markdown_table("### Findings: the analysis plan's verdicts", head, body)
    return table + one_map_note(design, link)


def _old_verdict(old: Mapping[str, str], finding: str) -> str:
    if finding in old:
        return old[finding]
    hits = [v for k, v in old.items() if k.split(" ")[0] == finding]  # "T1 fewer moves..."
    return hits[0] if hits else "–"


def completion_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """Completion probability (exact 95 % interval) and time to finish with stalled runs
    censored, per sweep, configuration and side."""
    if not rows:
        return ""
    head = ["sweep", "strategy", "robots", "side", "runs with a record / design", "completed"]
    head += ["P(complete) [95 % CI]", "KM median steps", "restricted mean steps (τ)", "ends"]
    body = []
    for r in rows:
        ran = int(r["ran"]) + int(r["failed"])
        body.append(
            [
                str(r["sweep"]),
                str(r["strategy"]),
                str(r["robots"]),
                str(r["side"]),
                f"{ran} / {r['design_runs']}"
                + (f" ({r['failed']} failed)" if int(r["failed"]) else ""),
                f"{r['completed']}",
                f"{_num(r['p_complete'], 2)} [{_num(r['p_low'], 2)}, {_num(r['p_high'], 2)}]",
                _num(r["km_median_steps"], 5)
                if _num(r["km_median_steps"]) != "–"
                else ("not reached" if ran else "–"),
                f"{_num(r['rmst_steps'], 5)} ({_num(r['tau_steps'], 5)})",
                str(r["ends"]),
            ]
        )
    return markdown_table(
        "### Completion and time to finish (stalled runs censored at their last step)", head, body
    )


def _padded_mean(series: Sequence[Sequence[float]]) -> np.ndarray:
    length = max(len(s) for s in series)
    arr = np.array([list(s) + [s[-1]] * (length - len(s)) for s in series], dtype=float)
    return arr.mean(axis=0)


def unique_data_figure(
    series: Mapping[tuple[str, str, int], Sequence[tuple[int, Sequence[float]]]], path: Path
) -> None:
    """Figs 6-7 on both bodies: mean unique data per robot over brain steps; rows = body,
    columns = strategy, one line per robot count. ``series``: (body, strategy, robots) ->
    [(record_every, mean_unique_data series) per run]."""
    bodies = [b for b in ("grid", "physics") if any(k[0] == b for k in series)]
    if not bodies:
        return
    counts = sorted({k[2] for k in series})
    fig, axes = plt.subplots(
        len(bodies), 2, figsize=(11, 3.4 * len(bodies)), squeeze=False, sharey=True
    )
    cmap = plt.get_cmap("viridis")
    for i, body in enumerate(bodies):
        for j, strategy in enumerate(("base", "rendezvous")):
            ax = axes[i][j]
            for c, n in enumerate(counts):
                runs = series.get((body, strategy, n))
                if not runs:
                    continue
                every = runs[0][0]
                mean = _padded_mean([s for _, s in runs])
                ax.plot(
                    np.arange(mean.size) * every,
                    mean,
                    color=cmap(c / max(1, len(counts) - 1)),
                    label=f"{n} robot{'s' if n > 1 else ''} ({len(runs)} runs)",
                )
            ax.set_title(f"{body} body, {strategy}", fontsize=10)
            ax.set_xlabel("brain step")
            if j == 0:
                ax.set_ylabel("mean unique data per robot")
            # a lone rendezvous robot never meets anyone (its data grows to ~25,000): a log
            # axis above 10 keeps the teams' tens to hundreds readable beside it
            ax.set_yscale("symlog", linthresh=10.0)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle(
        "Figs 6-7 on both bodies: unique data (held by one robot only) over time, "
        "rugged map, connectionTime max",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------- the study's own rovers
#: A folder whose findings are set beside an earlier reference's: (folder, what it was).
EARLIER = {
    "reference20": (
        "reference",
        "5 seeds, rovers before the redesign",
    )
}
LOS, RANGE, DATA = "line of sight", "range only", "line of sight, data link only"
#: The terrain sweep's radios whose runs are not exploration runs: a line-of-sight terrain run
#: is the exploration sweep's physics run (one run key), counted under exploration.
OWN_TERRAIN_RADIOS = (RANGE, DATA)


def _int(v: Any) -> int:
    try:
        return int(float(v))
    except (TypeError, ValueError):
        return 0


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def part_runs(folder: Path, part: str, whole: bool = False) -> list[dict[str, str]]:
    """The rows of ``{part}_runs.csv`` of the seeds the folder's design runs (a stage's first
    seeds: the table lists every seed of the plan, the ones not staged yet ``not run``, and a
    pass under way may have finished some of them already)."""
    import json

    try:
        d = json.loads((folder / "summary.json").read_text()).get("design") or {}
    except (OSError, ValueError):
        d = {}
    key = {"exploration": "explore_seeds"}.get(part, f"{part}_seeds")
    seeds = None if whole else d.get(key)
    rows = _read_csv(folder / f"{part}_runs.csv")
    return rows if seeds is None else [r for r in rows if _int(r["seed"]) < int(seeds)]


def rover_runs(folder: Path, whole: bool = False) -> list[dict[str, str]]:
    """Every distinct physics run of the exploration and terrain parts of the folder's design
    (``exploration_runs.csv``'s physics rows, ``terrain_runs.csv``'s range-only and data-link
    rows), any status; ``sweep`` added. ``whole``: of the plan's design, not only the seeds
    of the folder's stage."""
    rows = [
        {**r, "sweep": "exploration"}
        for r in part_runs(folder, "exploration", whole)
        if r["body"] == "physics"
    ]
    rows += [
        {**r, "sweep": "terrain"}
        for r in part_runs(folder, "terrain", whole)
        if r["radios"] in OWN_TERRAIN_RADIOS
    ]
    return rows


def _cause_key(loss: Mapping[str, str]) -> str:
    level = loss.get("hazard")
    where = f"level {level}" if level not in ("", None) else "level ?"
    fault = str(loss.get("fault") or "").strip()
    behind = _int(loss.get("dead_end_cells") or 0)
    return (
        f"{loss.get('manoeuvre') or '?'} on {where}"
        + (f" ({fault})" if fault else "")
        + (f", at the only way into a dead end of {behind} cells" if behind > 0 else "")
    )


def targets_markdown(folder: Path) -> str:
    """The rover targets measured on the folder's own physics exploration and terrain runs
    (``exploration_runs.csv``, ``terrain_runs.csv``, ``lost_rovers.csv``): rover runs, rovers
    tipped, fallen through the terrain, stranded and lost to faults, each with its causes."""
    runs = rover_runs(folder)
    if not runs:
        return "No per-run tables of the exploration and terrain parts in this folder.\n"
    ok = [r for r in runs if r["status"] == "ok"]
    failed = [r for r in runs if r["status"] not in ("ok", "not run")]
    rover_runs_ok = sum(_int(r["robots"]) for r in ok)
    design = sum(_int(r["robots"]) for r in runs)
    plan_runs = rover_runs(folder, whole=True)
    planned = sum(_int(r["robots"]) for r in plan_runs)
    losses = _read_csv(folder / "lost_rovers.csv")
    by: dict[str, list[Mapping[str, str]]] = {}
    for loss in losses:
        by.setdefault(str(loss.get("cause")), []).append(loss)

    def count(key: str) -> int:
        return sum(_int(r.get(key)) for r in ok)

    def causes(cause: str) -> str:
        rows = by.get(cause, [])
        if not rows:
            return ""
        kinds: dict[str, int] = {}
        for loss in rows:
            kinds[_cause_key(loss)] = kinds.get(_cause_key(loss), 0) + 1
        return "; ".join(f"{n} {k}" for k, n in sorted(kinds.items(), key=lambda kv: -kv[1]))

    tipped, fell, stranded = count("tipped"), count("fell_through_terrain"), count("stranded")
    faults = len(by.get("fault", []))
    done = sum(r["completed"] == "True" for r in ok)
    by_sweep = {
        s: (
            sum(1 for r in ok if r["sweep"] == s),
            sum(_int(r["robots"]) for r in ok if r["sweep"] == s),
        )
        for s in ("exploration", "terrain")
    }
    head = ["figure", "target", "measured"]
    body = [
        [
            "rover runs (a rover in a run)",
            "≥ 300",
            f"**{rover_runs_ok:,}** in {len(ok)} runs (exploration {by_sweep['exploration'][1]:,} "
            f"in {by_sweep['exploration'][0]}, terrain range-only and data-link "
            f"{by_sweep['terrain'][1]:,} in {by_sweep['terrain'][0]}) of the design's "
            f"{design:,} in {len(runs)}"
            + (
                f" (the whole plan's: {planned:,} in {len(plan_runs)})"
                if len(plan_runs) > len(runs)
                else ""
            )
            + (
                f"; {len(failed)} run{'s' * (len(failed) != 1)} failed (no record)"
                if failed
                else ""
            ),
        ],
        [
            "rovers tipped",
            "0 (≤ 1, its cause explained)",
            f"**{tipped}**" + (f": {causes('tipped')}" if tipped else ""),
        ],
        [
            "rovers fallen through the terrain",
            "0",
            f"**{fell}**" + (f": {causes('fell_through_terrain')}" if fell else ""),
        ],
        [
            "rovers stranded",
            "counted, with causes",
            f"**{stranded}**" + (f": {causes('stranded')}" if stranded else ""),
        ],
        ["rovers lost to an injected fault", "–", str(faults)],
        ["runs completed", "–", f"{done} of {len(ok)}"],
    ]
    title = (
        "### Rover targets on the study's own runs (physics exploration and terrain runs; a "
        "terrain line-of-sight run is an exploration run, counted once)"
    )
    text = markdown_table(title, head, body)
    text += (
        "\nCauses: manoeuvre and hazard level of the rover's cell when it was lost (the fault "
        "the rover reported, if any). Every lost rover, its run and cell: `lost_rovers.csv`; "
        "every run's rovers: `exploration_runs.csv`, `terrain_runs.csv`.\n"
    )
    return text


# ---------------------------------------------------------------------- F4 on both radios
def _f4_seeds(
    rows: Sequence[Mapping[str, str]], base_of: str, rdv_of: str, n: int
) -> dict[int, tuple[float, int]]:
    """seed -> (F4's relative effect (base - rendezvous) / base of mean unique data, rovers
    lost in the pair) over the seeds both runs completed; ``base_of`` / ``rdv_of``: the
    radios (or body) column values of the two arms."""
    idx = {(r["arm"], r["strategy"], _int(r["robots"]), _int(r["seed"])): r for r in rows}
    out = {}
    for (arm, strategy, robots, seed), b in idx.items():
        if (arm, strategy, robots) != (base_of, "base", n):
            continue
        v = idx.get((rdv_of, "rendezvous", n, seed))
        if v is None or not all(x["status"] == "ok" and x["completed"] == "True" for x in (b, v)):
            continue
        mb, mv = _float(b["mean_unique"]), _float(v["mean_unique"])
        if not (math.isfinite(mb) and math.isfinite(mv)) or mb == 0:
            continue
        out[seed] = ((mb - mv) / mb, _int(b.get("lost")) + _int(v.get("lost")))
    return out


def _f4_arms(folder: Path) -> tuple[list[dict[str, str]], dict[str, tuple[str, str]]]:
    """Run rows with an ``arm`` column (grid; the terrain part's radios) and each F4 arm's
    (base arm, rendezvous arm): a data-link-only rendezvous run is paired with the
    line-of-sight base run (a base station asks over no long link)."""
    rows = [{**r, "arm": "grid"} for r in part_runs(folder, "exploration") if r["body"] == "grid"]
    rows += [{**r, "arm": r["radios"]} for r in part_runs(folder, "terrain")]
    arms = {
        "grid, range only": ("grid", "grid"),
        f"physics, {RANGE}": (RANGE, RANGE),
        f"physics, {LOS}": (LOS, LOS),
        f"physics, {DATA}": (LOS, DATA),
    }
    return rows, arms


def _ci_cell(values: Sequence[float]) -> str:
    m, lo, hi = inference.t_interval(list(values), 0.95)
    if not values:
        return "– (0)"
    ci = f" [{lo:+.2f}, {hi:+.2f}]" if math.isfinite(lo) and math.isfinite(hi) else ""
    return f"{m:+.2f}{ci} ({len(values)})"


def f4_markdown(folder: Path) -> str:
    """F4 on the physics body on both radios (the terrain part: range only, line of sight,
    line of sight on the data link only) and on the grid, at the terrain part's robot counts:
    relative effect with 95 % t intervals over the seeds both runs completed, over every such
    seed and split by pairs with and without a lost rover."""
    rows, arms = _f4_arms(folder)
    counts = sorted({_int(r["robots"]) for r in rows if r["arm"] != "grid"})
    if not counts:
        return "No per-run tables of the terrain part in this folder.\n"
    head = ["robots", "arm (base / rendezvous radios)", "every complete pair", "no rover lost"]
    head += ["a rover lost", "pairs with a lost rover"]
    body = []
    for n in counts:
        for label, (b, v) in arms.items():
            seeds = _f4_seeds(rows, b, v, n)
            clean = [e for e, lost in seeds.values() if not lost]
            lossy = [e for e, lost in seeds.values() if lost]
            arm = label if b == v else f"{label} (base: {b})"
            body.append(
                [
                    str(n),
                    arm,
                    _ci_cell([e for e, _ in seeds.values()]),
                    "–" if label.startswith("grid") else _ci_cell(clean),
                    "–" if label.startswith("grid") else _ci_cell(lossy),
                    "–" if label.startswith("grid") else f"{len(lossy)} of {len(seeds)}",
                ]
            )
    title = (
        "### F4 on both radios: (base − rendezvous) / base of the mean unique data at risk, "
        "mean [95 % t interval] (seeds)"
    )
    return markdown_table(title, head, body) + (
        "\nPer seed, over the seeds whose base and rendezvous runs both completed (> 0: the "
        'paper\'s direction); "a rover lost": a rover of either run of the seed tipped, fell '
        "through the terrain, stranded or was taken out. The grid's runs are the exploration "
        "part's (radios by range alone; the grid loses no rover). Descriptive intervals, no "
        "multiplicity correction: the plan's verdicts on these runs are T3 (range only against "
        "line of sight) and T4 (data link only against line of sight) above.\n"
    )


def radio_markdown(folder: Path) -> str:
    """F4's attribution on both bodies from the folder's paired runs: F4 per arm, then the
    paired per-seed differences that split it into the rovers' part (physics range only -
    grid), the radio's (physics line of sight - range only) and the request link's (line of
    sight - line of sight on the data link only), each with a 95 % t interval."""
    rows, arms = _f4_arms(folder)
    counts = sorted({_int(r["robots"]) for r in rows if r["arm"] != "grid"})
    if not counts:
        return "No per-run tables of the terrain part in this folder.\n"
    per = {(n, label): _f4_seeds(rows, b, v, n) for n in counts for label, (b, v) in arms.items()}
    labels = list(arms)
    parts = (
        ("the rovers (physics − grid, both by range)", labels[1], labels[0]),
        ("one ray over the terrain, both links (line of sight − range only)", labels[2], labels[1]),
        ("the request link's ray (line of sight − data link only)", labels[2], labels[3]),
    )
    head = ["robots", *labels, *(p[0] for p in parts)]
    body = []
    for n in counts:
        cells = [str(n)] + [_ci_cell([e for e, _ in per[(n, lab)].values()]) for lab in labels]
        for _, a, b in parts:
            both = sorted(set(per[(n, a)]) & set(per[(n, b)]))
            cells.append(_ci_cell([per[(n, a)][s][0] - per[(n, b)][s][0] for s in both]))
        body.append(cells)
    seeds = sorted({_int(r["seed"]) for r in rows if r["status"] == "ok" and r["arm"] != "grid"})
    title = (
        f"F4 relative to the base runs' own data, paired by seed (`experiments/validation/"
        f"{folder.name}`, {len(seeds)} seed{'s' * (len(seeds) != 1)} with a terrain run), mean "
        "[95 % t interval] (seeds):"
    )
    return (
        title
        + "\n\n"
        + markdown_table("", head, body).lstrip("\n")
        + "\nA difference is per seed, over the seeds both of its arms completed; no "
        "multiplicity correction (the validation study's planned verdicts on the physics "
        "half: T3, T4 in docs/validation.md).\n"
    )


# ---------------------------------------------------------------------- the reviewer's reading
def plan_status(folder: Path) -> str:
    """How the distinct runs of the plan's design (``runs.csv``; a terrain line-of-sight row
    is an exploration run, counted once) stand: ok first, then each failure, then the runs
    not made yet."""
    status: dict[str, int] = {}
    for r in _read_csv(folder / "runs.csv"):
        if r["sweep"] == "terrain" and r["radios"] == LOS:
            continue
        status[r["status"]] = status.get(r["status"], 0) + 1
    order = sorted(status, key=lambda k: (k != "ok", k in ("not run", NOT_COMMITTED), k))
    named = {"not run": "not run yet"}
    said = ", ".join(f"{status[k]:,} {named.get(k, k)}" for k in order)
    return f"{said} (of {sum(status.values()):,})" if said else "none"


NOT_COMMITTED = "not in the committed outputs"


def _seed_span(n: int) -> str:
    """The first ``n`` seeds: "seed 0", "seeds 0–4"."""
    return "seed 0" if n == 1 else f"seeds 0–{n - 1}"


def _stage_line(folder: Path, summary: Mapping[str, Any]) -> str:
    """How far the folder's runs are through the plan's design."""
    d = summary.get("design") or {}
    planned = summary.get("plan_seeds") or {}
    passes = summary.get("passes") or []
    said = plan_status(folder)
    seeds = d.get("explore_seeds")
    whole = planned.get("explore", seeds)
    wall = summary.get("run_wall_s")
    took = ""
    if wall is not None:
        hours = float(wall) / 3600
        took = f"{hours:.1f} h" if hours >= 1 else f"{float(wall) / 60:.0f} min"
        took += " of wall on 2 workers"
    n_passes = (
        f"{len(passes)} pass{'es' * (len(passes) != 1)}" if passes else "its first pass under way"
    )
    if seeds is not None and whole is not None and seeds < whole:
        return (
            f"**A stage of the design: {_seed_span(seeds)} of the plan's {whole}** on every "
            f"sweep ({n_passes}{', ' + took if took else ''}); the plan's runs: "
            f"{said}. The verdicts are the plan's rule on the seeds run so far — provisional "
            f"until all {whole} seeds are in; a component with fewer than 2 complete seeds is "
            "inconclusive by rule."
        )
    return (
        f"**The whole design: {seeds} seeds** on every sweep"
        + (f" ({n_passes}, {took})" if passes and took else "")
        + f"; the plan's runs: {said}."
    )


def _p(c: Component, q: str) -> float:
    return c.adjusted.get(q, math.nan)


def _pfmt(v: float) -> str:
    if not math.isfinite(v):
        return "–"
    return "< 0.001" if v < 0.001 else f"{v:.3f}"


def _decides(cs: Sequence[Component]) -> str:
    """What decides a group of components sharing a verdict (their largest adjusted p of the
    deciding test, or what they lack)."""
    v = cs[0].verdict

    def worst(q: str) -> str:
        return _pfmt(max(_p(c, q) for c in cs))

    def best(q: str) -> str:
        return _pfmt(min(_p(c, q) for c in cs))

    if v == "holds":
        return (
            f"direction (p {worst('direction')}) and non-inferiority (p {worst('noninferiority')})"
        )
    if v == "holds in direction":
        return (
            f"direction (p {worst('direction')}); its size not shown (non-inferiority p "
            f"{best('noninferiority')} at best)"
        )
    if v == "weakens":
        return f"direction (p {worst('direction')}), weaker than the grid (p {worst('weakening')})"
    if v == "vanishes":
        return f"equivalent to 0 within the margin (p {worst('equivalence')})"
    if v == "reverses":
        return f"direction against the paper (p {worst('direction')})"
    few = [c for c in cs if c.n < 2]
    if len(few) == len(cs):
        return "fewer than 2 complete seeds"
    return (
        f"no test settles it (direction p {best('direction')}, equivalence p "
        f"{best('equivalence')} at best)" + (f"; {len(few)} with < 2 seeds" if few else "")
    )


def _effect(s: Any) -> str:
    if not math.isfinite(s.relative):
        return "–"
    if math.isfinite(s.rel_low) and math.isfinite(s.rel_high):
        return f"{s.relative:+.2f} [{s.rel_low:+.2f}, {s.rel_high:+.2f}]"
    return f"{s.relative:+.2f}"


def paper_markdown(folder: Path) -> str:
    """What the physics body says about the paper, from the folder's verdicts.csv,
    findings.csv, runs.csv and summary.json: the stage of the design, then per finding the
    plan's verdict, both bodies' relative effects per component with 95 % t intervals, and what
    decides each verdict (the paper's claims: the summary's ``claims``)."""
    import json

    from marsbullet.report.verdicts import from_row

    summary = json.loads((folder / "summary.json").read_text())
    comps = [from_row(r) for r in _read_csv(folder / "verdicts.csv")]
    findings = _read_csv(folder / "findings.csv")
    by: dict[str, list[Component]] = {}
    for c in comps:
        by.setdefault(c.finding, []).append(c)
    lines = [_stage_line(folder, summary), ""]
    for f in findings:
        cs = by.get(f["finding"], [])
        if not cs:
            continue
        key = f["finding"].split(" ")[0]
        sides = " → ".join(cs[0].labels)
        claim = (summary.get("claims") or {}).get(key, "")
        groups: dict[str, list[Component]] = {}
        for c in cs:
            groups.setdefault(c.verdict, []).append(c)
        decided = "; ".join(
            f"{v} ({', '.join(c.component.split('=')[-1] for c in g)}): {_decides(g)}"
            if len(cs) > 1
            else f"{v}: {_decides(g)}"
            for v, g in groups.items()
        )
        effects = "; ".join(
            f"{c.component.split('=')[-1]}: {_effect(c.grid)} → {_effect(c.physics)}"
            if len(cs) > 1
            else f"{_effect(c.grid)} → {_effect(c.physics)}"
            for c in cs
        )
        kind = cs[0].component.split("=")[0] if len(cs) > 1 else ""
        rank: dict[str, list[str]] = {}
        for c in cs:
            if c.rank_disagrees:
                rank.setdefault(c.rank_disagrees, []).append(c.component.split("=")[-1])
        lines.append(
            f"* **{f['finding']}**{' ' + claim if claim else ''}: **{f['verdict']}**. "
            f"Relative effect, {sides}{' by ' + kind if kind else ''}: {effects}. "
            f"Decided by: {decided}."
            + "".join(
                f" The signed-rank test decides {q} otherwise"
                + (f" at {', '.join(at)}" if len(cs) > 1 else "")
                + "."
                for q, at in rank.items()
            )
        )
    lines += [
        "",
        "Relative effect: the effect over the side's own baseline, > 0 the paper's direction; "
        "95 % t intervals over the paired seeds; p-values Holm-adjusted across the report's "
        "components (the analysis plan below).",
    ]
    return "\n".join(lines) + "\n"


def no_outputs(folder: Path) -> str:
    """The block of a folder with no outputs committed yet."""
    return (
        f"No outputs in `experiments/validation/{folder.name}/` yet: `sh "
        "experiments/validation/run_staged.sh` runs the design seed by seed into it, and "
        f"`marsbullet reproduce validation --out experiments/validation/{folder.name} "
        "--report-only --docs PAGE` writes this block from what it holds.\n"
    )


# ---------------------------------------------------------------------- generated docs
DOCS_PARTS = (
    "paper", "findings", "components", "completion", "runs", "rovers", "targets", "f4", "radio",
)  # fmt: skip


def docs_marker(folder: str, part: str, end: bool = False) -> str:
    """The comment around one generated block of docs/validation.md."""
    return (
        f"<!-- generated from experiments/validation/{folder} by `marsbullet reproduce "
        f"validation --report-only --docs`: {part} {'end' if end else 'begin'} -->"
    )


def _read_csv(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _old_rule(folder: Path) -> dict[str, str]:
    old: dict[str, str] = {}
    for name in ("verdicts_old_rule.csv", "terrain_verdicts_old_rule.csv"):
        old.update({r["finding"]: r["verdict"] for r in _read_csv(folder / name)})
    return old


def _span(values: Sequence[float], digits: int = 3, unit: str = "") -> str:
    v = [float(x) for x in values if x not in ("", None) and math.isfinite(float(x))]
    if not v:
        return "–"
    lo, med, hi = np.min(v), np.median(v), np.max(v)
    return f"{_num(lo, digits)}–{_num(hi, digits)}{unit} (median {_num(med, digits)}{unit})"


def runs_markdown(folder: Path) -> str:
    """The run figures of a reference folder, from its ``exploration_pairs.csv`` and
    ``summary.json``: ends, per-run wall and simulated time, physics / grid ratios."""
    import json

    pairs = _read_csv(folder / "exploration_pairs.csv")
    summary = json.loads((folder / "summary.json").read_text())
    d = summary["design"]
    ends: dict[str, int] = {}
    for p in pairs:
        ends[p["physics_termination"]] = ends.get(p["physics_termination"], 0) + 1
    done = [
        p
        for p in pairs
        if p["physics_termination"] == "completed" and p["grid_termination"] == "completed"
    ]

    def ratio(rows: Sequence[Mapping[str, str]], key: str) -> list[float]:
        return [
            float(p[f"physics_{key}"]) / float(p[f"grid_{key}"])
            for p in rows
            if float(p[f"grid_{key}"])
        ]

    speed = [
        float(p["sim_time_s"]) / float(p["wall_s"])
        for p in pairs
        if p.get("sim_time_s") and p.get("wall_s") and float(p["wall_s"])
    ]
    runs_ok = summary.get("runs_ok", {})
    lines = [
        "### Runs (from `exploration_pairs.csv` and `summary.json`)\n",
        f"* design: exploration {d['explore_seeds']} seeds × robots "
        f"{', '.join(map(str, d['explore_robots']))}; anomaly {d['anomaly_seeds']} seeds; "
        f"terrain {d['terrain_seeds']} seeds × robots {', '.join(map(str, d['terrain_robots']))}"
        f"; runs with a record: " + ", ".join(f"{k} {v}" for k, v in sorted(runs_ok.items())),
        f"* exploration pairs (both bodies): {len(pairs)}; physics ends: "
        + ", ".join(f"{v} {k}" for k, v in sorted(ends.items())),
        f"* physics exploration run, wall time: {_span([p['wall_s'] for p in pairs], 3, ' s')}"
        f"; simulated time: {_span([p['sim_time_s'] for p in pairs], 3, ' s')}; "
        f"simulated / wall: {_span(speed, 3, '×')}",
        f"* physics / grid moves per cell, per pair: {_span(ratio(pairs, 'moves_per_cell'))}; "
        f"over the pairs both completed: {_span(ratio(done, 'moves_per_cell'))}",
        f"* physics / grid steps to finish, pairs both completed: {_span(ratio(done, 'steps'))}",
        f"* sum of the physics exploration runs' wall time: "
        f"{_num(sum(float(p['wall_s']) for p in pairs if p.get('wall_s')), 5)} s",
        "* wall time of the `reproduce` that ran the runs: "
        + (
            f"{_num(summary['run_wall_s'], 4)} s ({float(summary['run_wall_s']) / 60:.1f} min)"
            if summary.get("run_wall_s") is not None
            else "not recorded (the folder was written with --report-only)"
        ),
    ]
    planned, passes = summary.get("plan_seeds") or {}, summary.get("passes") or []
    if planned and any(d.get(f"{k}_seeds", v) < v for k, v in planned.items()):
        lines.append(
            f"* **a stage of the design**: {d['explore_seeds']} of the plan's "
            f"{planned.get('explore')} seeds run so far, in {len(passes)} passes "
            "(`reproduce validation --seeds N` resumes it)"
        )
    if planned:  # a folder whose runs.csv lists every run of the plan's design
        lines.append(f"* every run of the plan's design (`runs.csv`): {plan_status(folder)}")
    if pairs and "crossings_per_move" in pairs[0]:  # the redesigned rovers: moves = distance
        lines.append(
            f"* cell-boundary crossings per move (2 m driven): "
            f"{_span([p['crossings_per_move'] for p in pairs])}; keep-out cells per physics "
            f"run: {_span([p['keep_out_cells'] for p in pairs])}"
        )
    if summary.get("physics_run_wall_s"):
        w = summary["physics_run_wall_s"]
        lines.append(
            f"* every physics run of the study (all sweeps), wall time: median "
            f"{_num(w.get('median'), 4)} s, max {_num(w.get('max'), 4)} s"
        )
    return "\n".join(lines) + "\n"


def docs_blocks(folder: Path) -> dict[str, str]:
    """The generated blocks of the validation pages for one reference folder, from its
    committed outputs (verdicts.csv, findings.csv, completion.csv, summary.json, ...); a
    folder without outputs yet gets a block saying so."""
    import json

    from marsbullet.report.verdicts import components_markdown, from_row

    if not (folder / "summary.json").is_file():
        return dict.fromkeys(DOCS_PARTS, no_outputs(folder))
    comps = [from_row(r) for r in _read_csv(folder / "verdicts.csv")]
    late = folder_post_hoc(folder)
    try:
        design = json.loads((folder / "summary.json").read_text()).get("design")
    except (OSError, ValueError):
        design = None
    link = f"#{MANY_MAPS_ANCHOR}"  # the blocks live on the page of the many-maps section
    earlier = []
    if folder.name in EARLIER:
        name, what = EARLIER[folder.name]
        before = folder.parent / name
        plan_verdicts = {
            r["finding"]: r["verdict"] if _int(r["runs_used"]) else "no complete pair"
            for r in _read_csv(before / "findings.csv")
        }
        earlier = [
            (f"`{name}/` ({what}): plan, post hoc", plan_verdicts),
            (f"`{name}/`: the first rule", _old_rule(before)),
        ]
    blocks = {
        "paper": paper_markdown(folder),
        "findings": findings_markdown(
            _read_csv(folder / "findings.csv"),
            _old_rule(folder),
            late,
            design,
            link,
            earlier=earlier,
        ),
        "components": components_markdown(
            comps, "Every component: both sides, 95 % t intervals", post_hoc=late
        )
        + one_map_note(design, link),
        "completion": completion_markdown(_read_csv(folder / "completion.csv")),
        "runs": runs_markdown(folder),
        "rovers": _rovers(folder),
        "targets": targets_markdown(folder),
        "f4": f4_markdown(folder),
        "radio": radio_markdown(folder),
    }
    note = stage_note(folder)  # every block of a stage says so (paper and runs: in full)
    return {k: v if k in ("paper", "runs") or not note else note + v for k, v in blocks.items()}


def stage_note(folder: Path) -> str:
    """One line for the blocks of a folder that is a stage of the plan's design ("" when it
    is the whole design, or made before stages were recorded)."""
    import json

    summary = json.loads((folder / "summary.json").read_text())
    planned = (summary.get("plan_seeds") or {}).get("explore")
    seeds = (summary.get("design") or {}).get("explore_seeds")
    if planned is None or seeds is None or seeds >= planned:
        return ""
    return (
        f"*A stage of the design: {_seed_span(seeds)} of the plan's {planned}; every figure "
        "below is of those seeds.*\n\n"
    )


def folder_post_hoc(folder: Path) -> bool:
    """Were the folder's runs made before the analysis plan its verdicts follow? Its
    summary.json says (``post_hoc``, written by the study); a folder from before that key
    was written is post hoc."""
    import json

    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return True
    return bool(summary.get("post_hoc", True))


def _rovers(folder: Path) -> str:
    """The rover summary and lost-rover table of a folder (summary.json, lost_rovers.csv)."""
    import json

    summary = json.loads((folder / "summary.json").read_text())
    losses = _read_csv(folder / "lost_rovers.csv")
    return rovers_markdown(summary.get("rovers") or {}, losses) if summary.get("rovers") else ""


def write_docs(folder: Path, page: Path) -> list[str]:
    """Replace every block of ``page`` generated from ``folder`` (by its name); returns the
    parts written. A page with none of them is left as it is."""
    text = page.read_text(encoding="utf-8")
    blocks = docs_blocks(folder)
    done = []
    for part, body in blocks.items():
        begin, end = docs_marker(folder.name, part), docs_marker(folder.name, part, end=True)
        if begin in text and end in text:
            head, rest = text.split(begin, 1)
            _, tail = rest.split(end, 1)
            text = f"{head}{begin}\n{body}{end}{tail}"
            done.append(part)
    if done:  # whole or not at all, like every other output
        from marsbullet.core.paths import atomic_write

        atomic_write(page, text.encode("utf-8"))
    return done


def docs_drift(folder: Path, page: Path) -> list[str]:
    """The parts of ``page`` generated from ``folder`` that no longer match its outputs."""
    text = page.read_text(encoding="utf-8")
    bad = []
    for part, body in docs_blocks(folder).items():
        begin, end = docs_marker(folder.name, part), docs_marker(folder.name, part, end=True)
        if begin in text and text.split(begin, 1)[1].split(end, 1)[0] != f"\n{body}":
            bad.append(part)
    return bad
