"""Where the grid's unique data at risk sits, by robot state, for 2-5 robots (rugged map).

    python experiments/exploration/odd_teams.py [--seeds 20] [--out DIR]
                                               [--docs docs/exploration.md] [--docs-only]

Runs the grid body (Table I's map, both strategies, connectionTime 100 and 400, 2-5 robots,
seeds 0..N-1: the reproduction's own runs) with a hook that reads, before every tick, each
robot's unique data (held by it alone) and its state: exploring below its threshold,
exploring at or above it (its request was turned down: every partner was busy or could not
reach a meeting), or on a transfer trip (to a meeting or the base, waiting there included).
The time mean of unique data per robot is split into those states' shares, so the odd team
sizes' excess can be located. Writes ``odd_teams.csv`` (one row per strategy,
connectionTime, robots) and ``odd_teams.png`` into ``--out``; ``--docs`` writes the table
into the page's generated block, ``--docs-only`` from the committed CSV without running (a
test checks the committed page against the committed CSV; the figure is redrawn from it).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.brain.exploration.mission import Mode
from marsbullet.core.docblocks import read_page, write_block
from marsbullet.core.errors import InputError
from marsbullet.episode.loop import Hook
from marsbullet.missions.exploration import Params, run

OUT = Path(__file__).parent / "odd_teams"
DOCS_WHO = "python experiments/exploration/odd_teams.py --docs"
STATES = ("explore", "declined", "trip")
LEGEND = {"explore": "exploring", "declined": "turned down, exploring on", "trip": "on a trip"}
FIELDS = (
    "strategy",
    "connection_time",
    "robots",
    "runs",
    "steps",
    "unique_time_mean",
    "unique_fig_mean",
    "explore_part",
    "declined_part",
    "trip_part",
    "explore_share",
    "declined_share",
    "trip_share",
    "trip_unique",
    "exchanges_per_robot_per_1000",
    "requests_turned_down",
)


class StateHook(Hook):
    """Per tick: each robot's unique data and state (index into ``STATES``)."""

    def __init__(self) -> None:
        self.unique: list[np.ndarray] = []
        self.state: list[list[int]] = []

    def before_tick(self, episode, tick: int) -> None:
        brain = episode.brain
        ct = brain.config.connection_time
        self.unique.append(brain.unique_data().astype(float))
        row = []
        for r in brain.robots:
            if r.mode in (Mode.TO_MEETING, Mode.TO_BASE, Mode.EXCHANGING):
                row.append(2)
            else:
                row.append(1 if r.new_data >= ct else 0)
        self.state.append(row)


def _padded(series: list[list[float]]) -> float:
    """Fig 7's plotted average: runs of unequal length, a finished run holding its last value
    (marsbullet.report.exploration's padded mean), then averaged over the plotted samples."""
    length = max(len(s) for s in series)
    arr = np.array([s + [s[-1]] * (length - len(s)) for s in series], dtype=float)
    return float(arr.mean())


def measure(seeds: int) -> list[dict[str, Any]]:
    rows = []
    for strategy in ("rendezvous", "base"):
        for ct in (100.0, 400.0):
            for n in (2, 3, 4, 5):
                part, share, trip_u, per_run, series = np.zeros(3), np.zeros(3), [], [], []
                steps, rate, down = [], [], []
                for seed in range(seeds):
                    hook = StateHook()
                    params = Params(map="rugged", strategy=strategy, robots=n, connection_time=ct)
                    rec = run(params, seed, [hook])
                    u, s = np.array(hook.unique), np.array(hook.state)
                    cells = u.size
                    for k in range(3):
                        part[k] += u[s == k].sum() / cells / seeds
                        share[k] += (s == k).mean() / seeds
                    if (s == 2).any():
                        trip_u.append(float(u[s == 2].mean()))
                    per_run.append(float(np.mean(rec["mean_unique_data"])))
                    series.append(rec["mean_unique_data"])
                    steps.append(rec["steps"])
                    rate.append(1000 * 2 * rec["exchanges"] / (n * rec["steps"]))
                    agreed = sum(e["kind"] == "meeting_agreed" for e in rec["events"])
                    down.append(rec["requests"] - agreed)
                if strategy == "base":  # a base exchange involves one robot
                    rate = [x / 2 for x in rate]
                rows.append(
                    {
                        "strategy": strategy,
                        "connection_time": int(ct),
                        "robots": n,
                        "runs": seeds,
                        "steps": round(float(np.mean(steps)), 1),
                        "unique_time_mean": round(float(np.mean(per_run)), 2),
                        "unique_fig_mean": round(_padded(series), 2),
                        **{
                            f"{k}_part": round(float(v), 2)
                            for k, v in zip(STATES, part, strict=True)
                        },
                        **{
                            f"{k}_share": round(float(v), 4)
                            for k, v in zip(STATES, share, strict=True)
                        },
                        "trip_unique": round(float(np.mean(trip_u)), 1) if trip_u else 0.0,
                        "exchanges_per_robot_per_1000": round(float(np.mean(rate)), 2),
                        "requests_turned_down": round(float(np.mean(down)), 2),
                    }
                )
                print(rows[-1], file=sys.stderr)
    return rows


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def docs_table(rows: list[dict[str, Any]]) -> str:
    """The page's table: per connectionTime and robot count, both strategies' time mean and
    the rendezvous mean split by state, with the time shares."""
    lines = [
        "| connectionTime | robots | base: unique, time mean | rendezvous: unique, time mean "
        "| of which exploring | turned down, exploring on | on a trip to a meeting "
        "| rendezvous time share: turned down / trip | unique on a trip "
        "| requests turned down per run | exchanges per robot per 1000 ticks "
        "| Fig 7 plotted average: rendezvous / base |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    by = {(r["strategy"], int(r["connection_time"]), int(r["robots"])): r for r in rows}
    for ct in (100, 400):
        for n in (2, 3, 4, 5):
            b, r = by[("base", ct, n)], by[("rendezvous", ct, n)]
            lines.append(
                f"| {ct} | {n} | {float(b['unique_time_mean']):.1f} "
                f"| {float(r['unique_time_mean']):.1f} | {float(r['explore_part']):.1f} "
                f"| {float(r['declined_part']):.1f} | {float(r['trip_part']):.1f} "
                f"| {100 * float(r['declined_share']):.1f} % / "
                f"{100 * float(r['trip_share']):.1f} % | {float(r['trip_unique']):.1f} "
                f"| {float(r['requests_turned_down']):.1f} "
                f"| {float(r['exchanges_per_robot_per_1000']):.1f} "
                f"| {float(r['unique_fig_mean']):.1f} / {float(b['unique_fig_mean']):.1f} |"
            )
    runs = rows[0]["runs"]
    lines.append("")
    lines.append(
        f"Rugged map, grid body, seeds 0-{int(runs) - 1} per row "
        "(`experiments/exploration/odd_teams/odd_teams.csv`). The three parts add up to the "
        "per-tick time mean (per robot, every tick of the run), which differs from the "
        "record's time mean (every 10th tick and the last) by sampling only; the Fig 7 "
        "average is over the figure's samples, finished runs held at their last value."
    )
    return "\n".join(lines)


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=False)
    by = {(r["strategy"], int(r["connection_time"]), int(r["robots"])): r for r in rows}
    robots = np.array([2, 3, 4, 5])
    colours = {"explore": "tab:green", "declined": "tab:red", "trip": "tab:orange"}
    for ax, ct in zip(axes, (100, 400), strict=True):
        bottom = np.zeros(4)
        for k in STATES:
            v = np.array([float(by[("rendezvous", ct, n)][f"{k}_part"]) for n in robots])
            ax.bar(robots, v, bottom=bottom, color=colours[k], label=f"rendezvous: {LEGEND[k]}")
            bottom += v
        base = [float(by[("base", ct, n)]["unique_time_mean"]) for n in robots]
        ax.plot(robots, base, "ko-", label="base station")
        ax.set_title(f"rugged, connectionTime {ct}")
        ax.set_xlabel("robots")
        ax.set_xticks(robots)
        ax.set_ylabel("unique data per robot, time mean")
    axes[0].legend(fontsize=8)
    fig.suptitle("Where the rendezvous team's unique data at risk sits (grid body)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--docs", type=Path, default=None, help="page with the table's block")
    ap.add_argument("--docs-only", action="store_true", help="table from --out, no runs")
    args = ap.parse_args(argv)
    try:
        if args.seeds < 1:
            raise InputError("--seeds", "must be at least 1")
        if args.docs is not None:
            read_page(args.docs, DOCS_WHO)  # fail before the runs
        if args.docs_only:
            if args.docs is None:
                raise InputError("--docs-only", "needs --docs PAGE")
            rows = read_rows(args.out / "odd_teams.csv")
            write_block(args.docs, DOCS_WHO, docs_table(rows))
            figure(rows, args.out / "odd_teams.png")
            return 0
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = measure(args.seeds)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "odd_teams.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    figure(rows, args.out / "odd_teams.png")
    if args.docs is not None:
        write_block(args.docs, DOCS_WHO, docs_table(read_rows(args.out / "odd_teams.csv")))
    print(docs_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
