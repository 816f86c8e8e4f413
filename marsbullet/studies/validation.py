"""The paired validation study: do the paper's findings, reproduced on the grid body, hold on
the physics body? (``marsbullet reproduce validation [--quick] [--out DIR]``)

Three sweeps through the resumable sweep runner (local processes or Dask), one store each under
``DIR/stores/``, every run paired by seed across bodies (same map, devils, start points):

* ``exploration``: rugged map, connectionTime max (400), both strategies, 1-5 robots, grid and
  physics -> F1-F4 and Figs 6-7 (unique data over time) on both bodies;
* ``anomaly``: flat and rugged, 2 and 5 robots, shared and not -> F5-F7 and Figs 4-5 on both;
* ``terrain``: physics only, rugged, radios needing line of sight vs range only, 3 and 5 rovers,
  both strategies -> the terrain-and-communication table and its paired verdicts.

``--quick`` runs the same pipeline on small maps written to ``DIR/maps/`` with 3 seeds; the
full design (:func:`design`) is what ``docs/validation.md`` describes. Verdicts follow
:mod:`marsbullet.report.verdicts`.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.report import validation as report
from marsbullet.report.anomaly import figure_4_5
from marsbullet.report.verdicts import Verdict, paired_verdict, verdicts_markdown

CONNECTION_MAX = 400.0  # the paper's maximum connectionTime (missions.exploration)
EARLY_STEPS = 3  # F6: "early in a run" = the first three brain steps


@dataclass(frozen=True)
class Design:
    """Everything that sizes the study (full or quick)."""

    quick: bool
    explore_map: str
    explore_robots: tuple[int, ...]
    explore_seeds: int
    anomaly_maps: dict[str, str]  # label -> map spec
    anomaly_robots: tuple[int, ...] = (2, 5)
    anomaly_seeds: int = 10
    anomaly_steps: int = 100
    terrain_map: str = "rugged"
    terrain_robots: tuple[int, ...] = (3, 5)
    terrain_seeds: int = 5
    timeout: float = 3600.0  # [s] per run: a stalled physics run fails, the study goes on
    # the paper's max; --quick scales it down with the map so robots still exchange data
    connection_time: float = CONNECTION_MAX
    notes: dict[str, str] = field(default_factory=dict)


def design(quick: bool, out: Path) -> Design:
    if not quick:
        return Design(
            quick=False,
            explore_map="rugged",
            explore_robots=(1, 2, 3, 4, 5),
            explore_seeds=5,
            anomaly_maps={"flat": "flat", "rugged": "rugged"},
        )
    maps = write_quick_maps(out / "maps")
    return Design(
        quick=True,
        explore_map=maps["explore"],
        explore_robots=(1, 3),
        explore_seeds=3,
        anomaly_maps={"flat": maps["flat"], "rugged": maps["rugged"]},
        anomaly_seeds=3,
        anomaly_steps=50,
        terrain_map=maps["explore"],
        terrain_robots=(3,),
        terrain_seeds=3,
        timeout=900.0,
        connection_time=40.0,
    )


def _relative_paths(value: Any, out: Path) -> Any:
    """Map paths under ``out`` written relative to it, so a copied output folder stays whole."""
    if isinstance(value, dict):
        return {k: _relative_paths(v, out) for k, v in value.items()}
    if isinstance(value, str) and "/" in value:
        try:
            return Path(value).resolve().relative_to(out.resolve()).as_posix()
        except ValueError:
            return value
    return value


QUICK_EXPLORE = 14  # cells a side of the quick exploration map
QUICK_ANOMALY = 40  # cells (m) a side of the quick anomaly maps


def write_quick_maps(folder: Path) -> dict[str, str]:
    """Small deterministic maps for ``--quick`` (seeded, so a rerun writes the same files)."""
    from marsbullet.core.seeding import Streams
    from marsbullet.terrain.maps import generate_rugged, save_npz

    folder.mkdir(parents=True, exist_ok=True)
    paths = {
        "explore": folder / f"rugged{QUICK_EXPLORE}.npz",
        "rugged": folder / f"rugged{QUICK_ANOMALY}.npz",
        "flat": folder / f"flat{QUICK_ANOMALY}.npy",
    }
    if not paths["explore"].exists():
        save_npz(generate_rugged(Streams(7), QUICK_EXPLORE, QUICK_EXPLORE), paths["explore"])
    if not paths["rugged"].exists():
        save_npz(generate_rugged(Streams(11), QUICK_ANOMALY, QUICK_ANOMALY), paths["rugged"])
    if not paths["flat"].exists():
        np.save(paths["flat"], np.ones((QUICK_ANOMALY, QUICK_ANOMALY), dtype=np.int64))
    return {k: str(v) for k, v in paths.items()}


def _toml(value: Any) -> str:
    return json.dumps(value)  # JSON scalars and lists are valid TOML


# Radios x strategy of the terrain sweep. "data": only the short-range data link needs line of
# sight, requests go by range alone. Only rendezvous runs ask over the long-range link, so a base
# run with "data" is the line-of-sight run itself: not run twice.
TERRAIN_CASES = (
    (True, "base"),
    (True, "rendezvous"),
    (False, "base"),
    (False, "rendezvous"),
    ("data", "rendezvous"),
)
RADIO_LABELS = {True: "line of sight", "data": "line of sight, data link only", False: "range only"}


def sweep_texts(d: Design) -> dict[str, str]:
    """The three sweep files (TOML); ``experiments/validation/*.toml`` hold the full ones."""
    explore = (
        'name = "validation-exploration"\ncommand = "explore"\n'
        f"seeds = {d.explore_seeds}\ntimeout = {d.timeout}\n\n[fixed]\n"
        f"map = {_toml(d.explore_map)}\nconnection_time = {d.connection_time}\n\n[grid]\n"
        '[grid]\nbody = ["grid", "physics"]\nstrategy = ["base", "rendezvous"]\n'
        f"robots = {_toml(list(d.explore_robots))}\n"
    ).replace("[grid]\n[grid]\n", "[grid]\n")
    anomaly = (
        'name = "validation-anomaly"\ncommand = "anomaly"\n'
        f"seeds = {d.anomaly_seeds}\ntimeout = {d.timeout}\n\n[fixed]\n"
        f"steps = {d.anomaly_steps}\nrecord_tracks = false\n\n[grid]\n"
        'body = ["grid", "physics"]\n'
        f"map = {_toml(list(d.anomaly_maps.values()))}\n"
        f"robots = {_toml(list(d.anomaly_robots))}\nshare = [true, false]\n"
    )
    terrain = (
        'name = "validation-terrain"\ncommand = "explore"\n'
        f"seeds = {d.terrain_seeds}\ntimeout = {d.timeout}\n\n[fixed]\n"
        f'body = "physics"\nmap = {_toml(d.terrain_map)}\n'
        f"connection_time = {d.connection_time}\n\n[grid]\n"
        f"robots = {_toml(list(d.terrain_robots))}\n"
    )
    for sight, strategy in TERRAIN_CASES:
        terrain += (
            f"\n[[cases]]\nradio_line_of_sight = {_toml(sight)}\nstrategy = {_toml(strategy)}\n"
        )
    return {"exploration": explore, "anomaly": anomaly, "terrain": terrain}


STORE = {"terrain": "exploration"}  # sweep -> store folder under DIR/stores, when shared


def run_sweeps(
    d: Design,
    out: Path,
    workers: int = 2,
    backend: str = "local",
    scheduler: str | None = None,
    only: tuple[str, ...] = ("exploration", "anomaly", "terrain"),
    run: bool = True,
) -> dict[str, list[dict[str, Any]]]:
    """Run (or resume) the sweeps; returns name -> records of the runs that finished ok.
    ``run=False`` runs nothing: the records of the runs the stores hold so far."""
    from marsbullet.sweep import ResultStore, parse_sweep, run_sweep

    out_records: dict[str, list[dict[str, Any]]] = {}
    for name, text in sweep_texts(d).items():
        if name not in only:
            continue
        sweep = parse_sweep(text, f"validation/{name}")
        # The terrain sweep's line-of-sight runs are exploration runs with the same params
        # (same run keys): one store, so they run once.
        store = out / "stores" / STORE.get(name, name)
        if run:
            t0 = time.perf_counter()
            result = run_sweep(sweep, store, backend=backend, workers=workers, scheduler=scheduler)
            sys.stderr.write(result.line() + f" [{time.perf_counter() - t0:.0f} s]\n")
        elif not store.exists():
            out_records[name] = []
            continue
        commits = {c["key"]: c for c in ResultStore(store).commits(t.key for t in sweep.tasks)}
        out_records[name] = [
            commits[t.key]["record"]
            for t in sweep.tasks
            if t.key in commits and commits[t.key]["status"] == "ok"
        ]
    return out_records


# ---------------------------------------------------------------------- effects per seed
def _p(rec: dict[str, Any], key: str) -> Any:
    return rec["params"][key]


def _index(records: list[dict[str, Any]], *keys: str) -> dict[tuple, dict[str, Any]]:
    return {(*(_p(r, k) for k in keys), r["seed"]): r for r in records}


def _mean_unique(rec: dict[str, Any]) -> float:
    return float(np.mean(rec["mean_unique_data"])) if rec["mean_unique_data"] else np.nan


def _peak_unique(rec: dict[str, Any]) -> float:
    peaks = rec.get("series", {}).get("max_unique_data") or [np.nan]
    return float(np.max(peaks))


def _if_finished(metric: Callable[[dict[str, Any]], float]) -> Callable[[dict[str, Any]], float]:
    """A run that did not finish the mission (every rover lost or stranded) has no finish time,
    and its moves per cell and unique data cover only the start of the map: NaN, so the verdicts
    leave that pair out on both bodies."""
    return lambda r: metric(r) if r["completed"] else math.nan


EXPLORE_METRICS = {
    "moves_per_cell": _if_finished(lambda r: float(r["movement_per_cell"])),
    "steps": _if_finished(lambda r: float(r["steps"])),
    "mean_unique": _if_finished(_mean_unique),
    "peak_unique": _if_finished(_peak_unique),
}


def _complete_seeds(idx: dict[tuple, dict], combos: list[tuple]) -> list[int]:
    """Seeds present for every key combination in ``combos`` (complete pairs)."""
    seeds = {k[-1] for k in idx}
    return sorted(s for s in seeds if all((*c, s) in idx for c in combos))


def _paired_seeds(idx: dict[tuple, dict], bodies: tuple, rest: list[tuple]) -> list[int]:
    """Seeds present for every body and every other key combination (complete pairs)."""
    return _complete_seeds(idx, [(b, *r) for b in bodies for r in rest])


def exploration_verdicts(records: list[dict[str, Any]], robots: tuple[int, ...]) -> list[Verdict]:
    idx = _index(records, "body", "strategy", "robots")
    bodies = ("grid", "physics")
    combos = [(s, n) for s in ("base", "rendezvous") for n in robots]
    seeds = _paired_seeds(idx, bodies, combos)
    if len(seeds) < 2:
        return []
    multi = [n for n in robots if n >= 2] or list(robots)

    def m(body, strategy, n, metric):
        return np.array([EXPLORE_METRICS[metric](idx[(body, strategy, n, s)]) for s in seeds])

    def diff(body, metric, counts):  # base minus rendezvous, one column per robot count
        return np.column_stack(
            [m(body, "base", n, metric) - m(body, "rendezvous", n, metric) for n in counts]
        )

    def fall(body):  # fewest minus most robots, one column per strategy
        lo, hi = min(robots), max(robots)
        return np.column_stack(
            [
                m(body, s, lo, "moves_per_cell") - m(body, s, hi, "moves_per_cell")
                for s in ("base", "rendezvous")
            ]
        )

    out = [
        paired_verdict(
            "F1",
            diff("grid", "moves_per_cell", robots),
            diff("physics", "moves_per_cell", robots),
            how="min",
            description="base minus rendezvous moves per cell, smallest over robot counts",
        ),
        paired_verdict(
            "F2",
            fall("grid"),
            fall("physics"),
            how="min",
            description=f"moves per cell with {min(robots)} minus {max(robots)} "
            "robots, smaller of the two strategies",
        ),
        paired_verdict(
            "F3",
            diff("grid", "steps", robots),
            diff("physics", "steps", robots),
            description="base minus rendezvous steps to finish, mean over robot counts",
        ),
        paired_verdict(
            "F4",
            diff("grid", "mean_unique", multi),
            diff("physics", "mean_unique", multi),
            description="base minus rendezvous time-mean unique data per robot, "
            "mean over counts >= 2",
        ),
    ]
    return out


def _error_curve(rec: dict[str, Any]) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in rec["distance_error"]], dtype=float)


def anomaly_verdicts(
    records: list[dict[str, Any]], maps: dict[str, str], robots: tuple[int, ...]
) -> list[Verdict]:
    idx = _index(records, "body", "map", "robots", "share")
    bodies = ("grid", "physics")
    out = []
    lo, hi = min(robots), max(robots)
    for label, spec in maps.items():
        combos = [(spec, n, sh) for n in robots for sh in (True, False)]
        seeds = _paired_seeds(idx, bodies, combos)
        if len(seeds) < 2:
            continue

        def curve(body, n, share, seeds=seeds, spec=spec):
            return [_error_curve(idx[(body, spec, n, share, s)]) for s in seeds]

        def auc(body, n, share):  # mean error over the run: faster convergence lowers it
            return np.array([np.nanmean(c) for c in curve(body, n, share)])

        def early(body, n, share):
            return np.array([np.nanmean(c[:EARLY_STEPS]) for c in curve(body, n, share)])

        def benefit(body, n):
            return auc(body, n, False) - auc(body, n, True)

        def f5(body):
            return np.column_stack([benefit(body, n) for n in robots])

        def f6(body):
            return np.column_stack([early(body, n, True) - early(body, n, False) for n in robots])

        out += [
            paired_verdict(
                f"F5 ({label})",
                f5("grid"),
                f5("physics"),
                how="min",
                description="not-shared minus shared mean distance error over the "
                "run [m], smaller over robot counts",
            ),
            paired_verdict(
                f"F6 ({label})",
                f6("grid"),
                f6("physics"),
                description=f"shared minus not-shared mean error over the first "
                f"{EARLY_STEPS} steps [m], mean over robot counts",
            ),
            paired_verdict(
                f"F7 ({label})",
                benefit("grid", hi) - benefit("grid", lo),
                benefit("physics", hi) - benefit("physics", lo),
                description=f"sharing benefit (F5) with {hi} minus {lo} robots [m]",
            ),
        ]
    return out


def terrain_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The terrain-and-communication table: mean and sd over seeds per configuration."""
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        groups[(_p(r, "radio_line_of_sight"), _p(r, "strategy"), _p(r, "robots"))].append(r)
    rows = []
    metrics = {
        "exchanges": lambda r: r["exchanges"],
        "aborted_meetings": lambda r: r["aborted_meetings"],
        "moves_per_cell": lambda r: r["movement_per_cell"],
        "peak_unique": _peak_unique,
        "mean_unique": _mean_unique,
        "steps": lambda r: r["steps"],
        "sim_time": lambda r: r.get("sim_time", np.nan),
        "completed": lambda r: float(r["completed"]),
    }
    order = list(RADIO_LABELS)
    for (los, strategy, n), recs in sorted(
        groups.items(), key=lambda kv: (order.index(kv[0][0]), *kv[0][1:])
    ):
        row: dict[str, Any] = {
            "radios": RADIO_LABELS[los],
            "strategy": strategy,
            "robots": n,
            "runs": len(recs),
        }
        for name, fn in metrics.items():
            vals = np.array([fn(r) for r in recs], dtype=float)
            vals = vals[~np.isnan(vals)]  # e.g. no sim_time in a record from the grid
            row[name] = round(float(vals.mean()), 3) if vals.size else math.nan
            row[f"{name}_sd"] = round(float(vals.std()), 3) if vals.size else math.nan
        rows.append(row)
    return rows


def terrain_verdicts(records: list[dict[str, Any]], robots: tuple[int, ...]) -> list[Verdict]:
    """The paper's ranking (rendezvous better), paired by seed: T1-T3 with range-only radios
    (in the ``grid_*`` columns) vs radios that need line of sight (``physics_*``); T4 is T3
    with only the data link needing line of sight (requests by range alone) on the left."""
    idx = _index(records, "radio_line_of_sight", "strategy", "robots")

    def seeds_with(*cases: tuple[Any, str]) -> list[int]:
        return _complete_seeds(idx, [(*c, n) for c in cases for n in robots])

    def diff(seeds, metric, rendezvous_radios, base_radios=None):
        base_radios = rendezvous_radios if base_radios is None else base_radios
        return np.column_stack(
            [
                [
                    EXPLORE_METRICS[metric](idx[(base_radios, "base", n, s)])
                    - EXPLORE_METRICS[metric](idx[(rendezvous_radios, "rendezvous", n, s)])
                    for s in seeds
                ]
                for n in robots
            ]
        )

    out = []
    seeds = seeds_with(*((los, st) for los in (False, True) for st in ("base", "rendezvous")))
    if len(seeds) >= 2:
        out += [
            paired_verdict(
                finding,
                diff(seeds, metric, False),
                diff(seeds, metric, True),
                how=how,
                description=f"base minus rendezvous {what} over counts",
                labels=("range only", "line of sight"),
            )
            for finding, metric, how, what in (
                ("T1 fewer moves per cell", "moves_per_cell", "min", "moves per cell, smallest"),
                ("T2 finishes sooner", "steps", "mean", "steps, mean"),
                ("T3 less data at risk", "mean_unique", "mean", "time-mean unique data, mean"),
            )
        ]
    seeds = seeds_with((True, "base"), (True, "rendezvous"), ("data", "rendezvous"))
    if len(seeds) >= 2:
        out.append(
            paired_verdict(
                "T4 less data at risk (requests by range)",
                diff(seeds, "mean_unique", "data", base_radios=True),
                diff(seeds, "mean_unique", True),
                description="T3 with requests needing range only (left) vs line of sight "
                "(right); the data link needs line of sight on both",
                labels=("requests by range", "line of sight"),
            )
        )
    return out


def exploration_pairs(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (strategy, robots, seed) run on both bodies: how each ended, the physics
    run's unreachable and stranded rovers, moves per cell on both, and the physics run's cost."""
    idx = _index(records, "body", "strategy", "robots")
    rows = []
    for (body, strategy, n, seed), g in sorted(idx.items(), key=lambda kv: kv[0][1:]):
        ph = idx.get(("physics", strategy, n, seed))
        if body != "grid" or ph is None:
            continue
        timing = ph.get("timing", {})
        rows.append(
            {
                "strategy": strategy,
                "robots": n,
                "seed": seed,
                "grid_termination": g["termination"],
                "grid_moves_per_cell": round(float(g["movement_per_cell"]), 3),
                # a grid move enters a cell, diagonal or not; a physics move is a cell size
                # driven: the grid's path length per move (diagonals sqrt 2) converts them
                "grid_path_per_move": _ratio(g.get("path_length_cells"), g.get("moves", 0)),
                "grid_steps": g["steps"],
                "physics_termination": ph["termination"],
                "unreachable_cells": ph["unreachable_cells"],
                "stranded": len(ph.get("stranded_robots", [])),
                "lost": len(ph.get("lost_robots", [])),
                "tipped": ph.get("tipped"),
                "fell_through_terrain": ph.get("fell_through_terrain"),
                "keep_out_cells": ph.get("unreachable", {}).get("keep_out"),
                "physics_moves_per_cell": round(float(ph["movement_per_cell"]), 3),
                # moves on physics are distance / cell size; the cell-boundary crossings the
                # brain counted, per move (wobble across cell edges counts every time)
                "crossings_per_move": _ratio(ph.get("cell_crossings"), ph.get("moves", 0)),
                "physics_steps": ph["steps"],
                "sim_time_s": ph.get("sim_time"),
                "wall_s": timing.get("wall_s"),
                "peak_rss_mb": timing.get("peak_rss_mb"),
            }
        )
    return rows


def lost_rovers(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Every physics exploration rover that left the mission, one row each: the run's
    configuration and seed, and the body's loss record (cause, manoeuvre, hazard level...)."""
    rows = []
    for r in records:
        if _p(r, "body") != "physics":
            continue
        for loss in r.get("lost_rovers", []):
            rows.append(
                {
                    "strategy": _p(r, "strategy"),
                    "robots": _p(r, "robots"),
                    "seed": r["seed"],
                    **{k: loss.get(k) for k in ("robot", "cause", "manoeuvre", "hazard", "time")},
                    "cell": "{},{}".format(*loss["cell"]) if loss.get("cell") else "",
                    "fault": loss.get("fault", ""),
                    "peak_tilt_last_10s_deg": max(loss.get("tilt_deg") or [0.0]),
                }
            )
    return rows


def rover_summary(pairs: list[dict[str, Any]], records: list[dict[str, Any]]) -> dict[str, Any]:
    """The rover figures of the exploration runs: rovers driven and lost by cause, lone
    base-station runs completed, and the physics / grid moves-per-cell ratio over the pairs."""
    physics = [r for r in records if _p(r, "body") == "physics"]
    ratios = [
        p["physics_moves_per_cell"] / p["grid_moves_per_cell"]
        for p in pairs
        if p["grid_moves_per_cell"]
    ]
    # the same against the grid's path length (a diagonal move is sqrt 2 cell sizes driven)
    by_path = [
        r / p["grid_path_per_move"]
        for r, p in zip(ratios, (p for p in pairs if p["grid_moves_per_cell"]), strict=True)
        if p.get("grid_path_per_move")
    ]
    lone = [p for p in pairs if p["strategy"] == "base" and p["robots"] == 1]
    return {
        "physics_runs": len(physics),
        "rovers": int(sum(_p(r, "robots") for r in physics)),
        "lost_by_cause": dict(
            sorted(Counter(row["cause"] for row in lost_rovers(records)).items())
        ),
        "lone_base_completed": f"{sum(p['physics_termination'] == 'completed' for p in lone)}"
        f" of {len(lone)}",
        "moves_ratio": {
            "median": round(float(np.median(ratios)), 3) if ratios else None,
            "min": round(float(np.min(ratios)), 3) if ratios else None,
            "max": round(float(np.max(ratios)), 3) if ratios else None,
        },
        "moves_ratio_vs_grid_path": {
            "median": round(float(np.median(by_path)), 3) if by_path else None,
            "min": round(float(np.min(by_path)), 3) if by_path else None,
            "max": round(float(np.max(by_path)), 3) if by_path else None,
        },
    }


def _ratio(a: float | None, b: float) -> float | None:
    return None if a is None or not b else round(float(a) / float(b), 3)


# ---------------------------------------------------------------------- the whole study
def reproduce(
    out: Path,
    quick: bool = False,
    workers: int = 2,
    backend: str = "local",
    scheduler: str | None = None,
    report_only: bool = False,
) -> list[str]:
    """Run (or resume) the study and write its tables and figures to ``out``;
    ``report_only``: write them from the runs finished so far, running nothing (verdicts use
    the seeds complete on both bodies)."""
    out.mkdir(parents=True, exist_ok=True)
    d = design(quick, out)
    t0 = time.perf_counter()
    recs = run_sweeps(d, out, workers, backend, scheduler, run=not report_only)
    wall = time.perf_counter() - t0
    files = []

    verdicts = exploration_verdicts(recs["exploration"], d.explore_robots)
    verdicts += anomaly_verdicts(recs["anomaly"], d.anomaly_maps, d.anomaly_robots)
    terrain = terrain_verdicts(recs["terrain"], d.terrain_robots)
    rows = [v.row() for v in verdicts]
    report.write_csv(rows, out / "verdicts.csv")
    report.write_csv([v.row() for v in terrain], out / "terrain_verdicts.csv")
    t_rows = terrain_rows(recs["terrain"])
    report.write_csv(t_rows, out / "terrain_comm.csv")
    pairs = exploration_pairs(recs["exploration"])
    report.write_csv(pairs, out / "exploration_pairs.csv")
    losses = lost_rovers(recs["exploration"])
    report.write_csv(losses, out / "lost_rovers.csv")
    rovers = rover_summary(pairs, recs["exploration"])
    md = [
        f"# Paired validation: grid vs physics ({'quick' if quick else 'full'} design)\n",
        verdicts_markdown(verdicts, "Paper findings: grid vs physics"),
        report.pairs_markdown(pairs),
        report.rovers_markdown(rovers, losses),
        report.terrain_markdown(t_rows),
        verdicts_markdown(
            terrain,
            "Terrain and communication, physics body: radios needing line of sight "
            "(physics_*) vs range-only radios (T1-T3) or a range-only request link (T4) "
            "(grid_*)",
        ),
    ]
    (out / "verdicts.md").write_text("\n".join(md))
    files += [
        "verdicts.csv",
        "verdicts.md",
        "terrain_comm.csv",
        "terrain_verdicts.csv",
        "exploration_pairs.csv",
        "lost_rovers.csv",
    ]
    report.effects_figure(verdicts + terrain, out / "effects.png")
    files.append("effects.png")

    series = defaultdict(list)
    paired = {(p["strategy"], p["robots"], p["seed"]) for p in pairs}  # seeds on both bodies
    for r in recs["exploration"]:
        if (_p(r, "strategy"), _p(r, "robots"), r["seed"]) not in paired:
            continue
        series[(_p(r, "body"), _p(r, "strategy"), _p(r, "robots"))].append(
            (r["record_every"], r["mean_unique_data"])
        )
    report.unique_data_figure(dict(series), out / "figs6_7_unique_data.png")
    files.append("figs6_7_unique_data.png")
    for label, spec in d.anomaly_maps.items():
        for body in ("grid", "physics"):
            groups = defaultdict(list)
            for r in recs["anomaly"]:
                if _p(r, "body") == body and _p(r, "map") == spec:
                    groups[(_p(r, "robots"), _p(r, "share"))].append(r)
            if groups:
                name = f"figs4_5_{body}_{label}.png"
                figure_4_5(
                    dict(groups),
                    out / name,
                    suptitle=f"{body} body, {label} map: median and IQR over "
                    f"{d.anomaly_seeds} seeds",
                )
                files.append(name)
    physics_wall = [
        r["timing"]["wall_s"]
        for rs in recs.values()
        for r in rs
        if "timing" in r and r["params"].get("body") == "physics"
    ]
    summary = {
        "design": _relative_paths(asdict(d), out),
        "runs_ok": {k: len(v) for k, v in recs.items()},
        "report_only": report_only,
        "physics_exploration_terminations": dict(
            sorted(Counter(p["physics_termination"] for p in pairs).items())
        ),
        "rovers": rovers,
        "wall_s": round(wall, 1),
        "physics_run_wall_s": {
            "median": round(float(np.median(physics_wall)), 2) if physics_wall else None,
            "max": round(float(np.max(physics_wall)), 2) if physics_wall else None,
        },
        "verdicts": {v.finding: v.verdict for v in verdicts + terrain},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    files.append("summary.json")
    return files
