"""Tables and figures of the paired validation study (data in, files out; no simulation)."""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from marsbullet.report.verdicts import Verdict, grid_alone

BODY_COLOURS = {"grid": "#1f77b4", "physics": "#d62728"}
VERDICT_COLOURS = {
    "holds": "#2ca02c",
    "weakens": "#ff7f0e",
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
        head += ["time"]
        head += ["fault", "peak_tilt_last_10s_deg"]
        body = [[str(row.get(h, "")) for h in head] for row in losses]
        text.append(markdown_table("#### Lost rovers", head, body))
    return "\n".join(text)


def effects_figure(verdicts: Sequence[Verdict], path: Path) -> None:
    """Each finding's effect on both bodies side by side (95 % bootstrap intervals); the
    panel title carries the verdict in its colour and what the grid shows on its own (the
    verdict is agreement with the grid, not with the paper). Each verdict names its two sides:
    terrain rows (T*) compare two radio models instead of the two bodies."""
    n = len(verdicts)
    if n == 0:
        return
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.0 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    for ax, v in zip(axes.ravel(), verdicts, strict=False):
        vals = [v.grid_effect, v.physics_effect]
        lo = [v.grid_ci_low, v.physics_ci_low]
        hi = [v.grid_ci_high, v.physics_ci_high]
        err = np.array(
            [
                [max(0.0, a - b) for a, b in zip(vals, lo, strict=True)],
                [max(0.0, b - a) for a, b in zip(vals, hi, strict=True)],
            ]
        )
        ax.bar(
            [0, 1],
            vals,
            yerr=err,
            capsize=5,
            color=[BODY_COLOURS["grid"], BODY_COLOURS["physics"]],
            alpha=0.85,
        )
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_xticks([0, 1], v.labels, fontsize=9)
        ax.set_title(
            f"{v.finding}: {v.verdict}\n({v.labels[0]}: {grid_alone(v)})",
            fontsize=9,
            color=VERDICT_COLOURS.get(v.verdict, "black"),
        )
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(
        "Effect in the paper's direction (> 0 = the finding), 95 % bootstrap CI over paired seeds",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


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
