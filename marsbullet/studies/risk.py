"""Does the paper's risk argument hold when robots actually fail? (``marsbullet reproduce risk``)

The paper argues from a proxy: the unique data at risk over time (data held by one robot only,
Figs 6-7) — less of it, as with rendezvous, means less to lose if a robot fails. Here robots
fail for real, on the grid body, through the sweep runner, in two stages:

1. **baseline** — rugged map, connectionTime max (Table I's setting), base vs rendezvous x 1-5
   robots x link dropout 0 / 0.1 / 0.3 / 0.5 x ``seeds`` seeds. The dropout-0 runs are the
   fault-free references (and the same runs, with the same keys, as the exploration study's).
2. **loss** — the same configurations without dropout, each seed losing one robot (uniformly
   drawn) at a tick drawn uniformly from 1..T-1, T the configuration's shortest fault-free run
   (``lose:any@1-{T-1}``): every loss happens while the mission is still going, and the run is
   the fault-free one up to the loss (same seed, separate ``faults`` stream).

Per configuration this compares the real loss (``lost_unique_data``, ``cells_lost``), the extra
moves and ticks to finish (paired with the fault-free run of the same seed) with the proxy: the
time average over the loss window of the fault-free run's mean unique data per robot — the
expected data lost when a uniformly drawn robot fails at a uniformly drawn tick.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

MAP = "rugged"
CONNECTION_TIME = 400.0  # CONNECTION_TIMES["max"], Table I's setting
STRATEGIES = ("base", "rendezvous")
ROBOTS = (1, 2, 3, 4, 5)
DROPOUTS = (0.0, 0.1, 0.3, 0.5)
SEEDS = 20


def _faults(p: float) -> list[str]:
    return [] if p == 0 else [f"dropout:{p:g}"]


def baseline_sweep_text(seeds: int = SEEDS, robots: tuple[int, ...] = ROBOTS) -> str:
    """Stage 1 as sweep-file text: strategies x robots x dropout rates x seeds."""
    faults = ", ".join(json.dumps(_faults(p)) for p in DROPOUTS)
    return (
        'name = "risk-baseline"\n'
        'description = "marsbullet reproduce risk: fault-free and dropout runs"\n'
        'command = "explore"\n'
        f"seeds = {seeds}\n\n"
        "[fixed]\n"
        f'map = "{MAP}"\n'
        f"connection_time = {CONNECTION_TIME!r}\n\n"
        "[grid]\n"
        f"strategy = {json.dumps(list(STRATEGIES))}\n"
        f"robots = {json.dumps(list(robots))}\n"
        f"faults = [{faults}]\n"
    )


def loss_window(baseline: list[dict[str, Any]]) -> dict[tuple[str, int], int]:
    """Last tick a loss may be drawn at, per (strategy, robots): the shortest fault-free run - 1."""
    steps: dict[tuple[str, int], list[int]] = defaultdict(list)
    for rec in baseline:
        if not rec["params"].get("faults"):
            steps[(rec["params"]["strategy"], rec["params"]["robots"])].append(rec["steps"])
    return {key: max(1, min(v) - 1) for key, v in sorted(steps.items())}


def loss_sweep_text(windows: dict[tuple[str, int], int], seeds: int = SEEDS) -> str:
    """Stage 2 as sweep-file text: one case per configuration, one robot lost per run."""
    lines = [
        'name = "risk-loss"',
        'description = "marsbullet reproduce risk: one robot lost at a uniform time"',
        'command = "explore"',
        f"seeds = {seeds}",
        "",
        "[fixed]",
        f'map = "{MAP}"',
        f"connection_time = {CONNECTION_TIME!r}",
    ]
    for (strategy, robots), last in windows.items():
        lines += [
            "",
            "[[cases]]",
            f'strategy = "{strategy}"',
            f"robots = {robots}",
            f'faults = ["lose:any@1-{last}"]',
        ]
    return "\n".join(lines) + "\n"


def _records(sweep, store: Path) -> list[dict[str, Any]]:
    from marsbullet.sweep import ResultStore

    commits = {c["key"]: c for c in ResultStore(store).commits(t.key for t in sweep.tasks)}
    records = [
        commits[t.key]["record"]
        for t in sweep.tasks
        if t.key in commits and commits[t.key]["status"] == "ok"
    ]
    if len(records) < len(sweep.tasks):
        sys.stderr.write(f"warning: {len(sweep.tasks) - len(records)} runs of {store} missing\n")
    return records


def run_stages(
    out: Path, seeds: int, workers: int, robots: tuple[int, ...] = ROBOTS
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Both stages through the resumable sweep runner (stores in ``out/store/{baseline,loss}``)."""
    from marsbullet.sweep import parse_sweep, run_sweep

    stage1 = parse_sweep(baseline_sweep_text(seeds, robots), "marsbullet reproduce risk")
    result = run_sweep(stage1, out / "store" / "baseline", workers=workers)
    sys.stderr.write(result.line() + "\n")
    baseline = _records(stage1, out / "store" / "baseline")
    stage2 = parse_sweep(loss_sweep_text(loss_window(baseline), seeds), "marsbullet reproduce risk")
    result = run_sweep(stage2, out / "store" / "loss", workers=workers)
    sys.stderr.write(result.line() + "\n")
    return baseline, _records(stage2, out / "store" / "loss")


def _window_mean(rec: dict[str, Any], last: int) -> float:
    """Time average of mean unique data per robot over ticks 0..last (the paper's proxy)."""
    every = rec["record_every"]
    series = rec["mean_unique_data"][: last // every + 1]
    return float(np.mean(series)) if series else 0.0


def _mean(values: list[float]) -> float:
    return round(float(np.mean(values)), 2) if values else float("nan")


def _sem(values: list[float]) -> float:
    n = len(values)
    return round(float(np.std(values, ddof=1) / np.sqrt(n)), 2) if n > 1 else 0.0


def loss_rows(baseline: list[dict[str, Any]], loss: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (strategy, robots): the proxy beside the real loss and its cost."""
    windows = loss_window(baseline)
    ref = {
        (r["params"]["strategy"], r["params"]["robots"], r["seed"]): r
        for r in baseline
        if not r["params"].get("faults")
    }
    groups: dict[tuple[str, int], list[dict[str, Any]]] = defaultdict(list)
    for rec in loss:
        groups[(rec["params"]["strategy"], rec["params"]["robots"])].append(rec)
    rows = []
    for (strategy, n), recs in sorted(groups.items()):
        last = windows[(strategy, n)]
        keys = [(strategy, n, r["seed"]) for r in recs]
        pairs = [(r, ref[k]) for r, k in zip(recs, keys, strict=True) if k in ref]
        proxy = [_window_mean(b, last) for _, b in pairs]
        lost = [r["lost_unique_data"] for r in recs]
        done = [(r, b) for r, b in pairs if r["completed"] and b["completed"]]
        extra_steps = [r["steps"] - b["steps"] for r, b in done]
        extra_moves = [r["moves"] - b["moves"] for r, b in done]
        rows.append(
            {
                "strategy": strategy,
                "robots": n,
                "runs": len(recs),
                "completed": sum(r["completed"] for r in recs),
                "loss_window": last,
                "proxy_unique_at_risk": _mean(proxy),
                "proxy_sem": _sem(proxy),
                "lost_unique_data": _mean(lost),
                "lost_sem": _sem(lost),
                # of the data the fault-free run gathers (a loss run's own total shrinks)
                "lost_pct_of_data": _mean(
                    [100 * r["lost_unique_data"] / max(1, b["data_total"]) for r, b in pairs]
                ),
                "cells_lost": _mean([r["cells_lost"] for r in recs]),
                "baseline_steps": _mean([b["steps"] for _, b in pairs]),
                "extra_steps": _mean(extra_steps),
                "extra_steps_sem": _sem(extra_steps),
                "extra_steps_pct": _mean(
                    [100 * (r["steps"] - b["steps"]) / b["steps"] for r, b in done]
                ),
                "extra_moves": _mean(extra_moves),
                "aborted_meetings": _mean([r["aborted_meetings"] for r in recs]),
            }
        )
    return rows


def dropout_rows(baseline: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (strategy, robots, dropout rate)."""
    groups: dict[tuple[str, int, float], list[dict[str, Any]]] = defaultdict(list)
    for rec in baseline:
        faults = rec["params"].get("faults") or []
        p = float(faults[0].split(":")[1]) if faults else 0.0
        groups[(rec["params"]["strategy"], rec["params"]["robots"], p)].append(rec)
    rows = []
    for (strategy, n, p), recs in sorted(groups.items()):
        rows.append(
            {
                "strategy": strategy,
                "robots": n,
                "dropout": p,
                "runs": len(recs),
                "completed": sum(r["completed"] for r in recs),
                "steps": _mean([r["steps"] for r in recs]),
                "moves_per_cell": round(float(np.mean([r["movement_per_cell"] for r in recs])), 4),
                "unique_at_risk": _mean([float(np.mean(r["mean_unique_data"])) for r in recs]),
                "peak_unique": _mean([max(r["series"]["max_unique_data"]) for r in recs]),
                "exchanges": _mean([r["exchanges"] for r in recs]),
                "dropped_links": _mean([r["dropped_links"] for r in recs]),
                "aborted_meetings": _mean([r["aborted_meetings"] for r in recs]),
            }
        )
    return rows


RUN_COLUMNS = (
    "seed",
    "steps",
    "moves",
    "completed",
    "termination",
    "movement_per_cell",
    "exchanges",
    "aborted_meetings",
    "data_total",
    "lost_robots",
    "lost_unique_data",
    "cells_lost",
    "dropped_links",
    "extra_moves_after_loss",
)


def run_rows(records: list[dict[str, Any]], stage: str) -> list[dict[str, Any]]:
    """Compact per-run rows (no series) for the CSV beside the tables."""
    return [
        {
            "stage": stage,
            "strategy": r["params"]["strategy"],
            "robots": r["params"]["robots"],
            "faults": " ".join(r["params"].get("faults") or []),
            **{c: r[c] for c in RUN_COLUMNS},
        }
        for r in records
    ]


def reproduce(out: Path, seeds: int = SEEDS, workers: int = 2) -> list[str]:
    """Run the study and write its tables and figures into ``out``; the files written."""
    from marsbullet.report import risk as report

    baseline, loss = run_stages(out, seeds, workers)
    losses = loss_rows(baseline, loss)
    drops = dropout_rows(baseline)
    report.write_csv(losses, out / "risk_loss.csv")
    report.write_csv(drops, out / "risk_dropout.csv")
    report.write_csv(run_rows(baseline, "baseline") + run_rows(loss, "loss"), out / "runs.csv")
    (out / "risk.md").write_text(report.markdown(losses, drops, seeds))
    report.loss_figure(losses, out / "risk_loss.png")
    report.dropout_figure(drops, out / "risk_dropout.png")
    return ["risk.md", "risk_loss.csv", "risk_dropout.csv", "runs.csv", "risk_loss.png",
            "risk_dropout.png", "store/"]  # fmt: skip
