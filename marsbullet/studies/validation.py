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
full design (:func:`design`) is what ``docs/validation.md`` describes. The analysis follows its
plan (:mod:`marsbullet.studies.plan`): per-seed effects per component
(:mod:`marsbullet.studies.validation_effects`), verdicts by :mod:`marsbullet.report.verdicts`.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import Counter, defaultdict
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.report import validation as report
from marsbullet.report.anomaly import figure_4_5
from marsbullet.report.verdicts import adjust, components_markdown, finding_rows
from marsbullet.studies import plan
from marsbullet.studies import validation_effects as effects
from marsbullet.sweep.sweepfile import toml_value

CONNECTION_MAX = 400.0  # the paper's maximum connectionTime (missions.exploration)


@dataclass(frozen=True)
class Design:
    """Everything that sizes the study (full or quick)."""

    quick: bool
    explore_map: str
    explore_robots: tuple[int, ...]
    explore_seeds: int
    anomaly_maps: dict[str, str]  # label -> map spec
    anomaly_robots: tuple[int, ...] = plan.ROBOTS["anomaly"]
    anomaly_seeds: int = plan.SEEDS["anomaly"]
    anomaly_steps: int = 100
    terrain_map: str = "rugged"
    terrain_robots: tuple[int, ...] = plan.ROBOTS["terrain"]
    terrain_seeds: int = plan.SEEDS["terrain"]
    timeout: float = 3600.0  # [s] per run: a stalled physics run fails, the study goes on
    # the paper's max; --quick scales it down with the map so robots still exchange data
    connection_time: float = CONNECTION_MAX
    notes: dict[str, str] = field(default_factory=dict)


def design(quick: bool, out: Path) -> Design:
    """The full or quick design; seeds and robot counts from the analysis plan."""
    if not quick:
        return Design(
            quick=False,
            explore_map="rugged",
            explore_robots=plan.ROBOTS["exploration"],
            explore_seeds=plan.SEEDS["exploration"],
            anomaly_maps={"flat": "flat", "rugged": "rugged"},
        )
    maps = write_quick_maps(out / "maps")
    return Design(
        quick=True,
        explore_map=maps["explore"],
        explore_robots=plan.QUICK_ROBOTS["exploration"],
        explore_seeds=plan.QUICK_SEEDS,
        anomaly_maps={"flat": maps["flat"], "rugged": maps["rugged"]},
        anomaly_robots=plan.QUICK_ROBOTS["anomaly"],
        anomaly_seeds=plan.QUICK_SEEDS,
        anomaly_steps=50,
        terrain_map=maps["explore"],
        terrain_robots=plan.QUICK_ROBOTS["terrain"],
        terrain_seeds=plan.QUICK_SEEDS,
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
# the quick exploration map's generator seed: one whose relief cuts links (on the grid with the
# ray radio, 3 of the 6 quick 3-robot runs differ from range only; seed 7's map: 1), so the quick
# design's terrain rows compare different runs
QUICK_EXPLORE_SEED = 4
QUICK_ANOMALY = 40  # cells (m) a side of the quick anomaly maps


def write_quick_maps(folder: Path) -> dict[str, str]:
    """Small deterministic maps for ``--quick`` (seeded, so a rerun writes the same files)."""
    from marsbullet.core.seeding import Streams
    from marsbullet.terrain.maps import generate_rugged, save_npz

    folder.mkdir(parents=True, exist_ok=True)
    paths = {
        "explore": folder / f"rugged{QUICK_EXPLORE}_seed{QUICK_EXPLORE_SEED}.npz",
        "rugged": folder / f"rugged{QUICK_ANOMALY}.npz",
        "flat": folder / f"flat{QUICK_ANOMALY}.npy",
    }
    if not paths["explore"].exists():
        save_npz(
            generate_rugged(Streams(QUICK_EXPLORE_SEED), QUICK_EXPLORE, QUICK_EXPLORE),
            paths["explore"],
        )
    if not paths["rugged"].exists():
        save_npz(generate_rugged(Streams(11), QUICK_ANOMALY, QUICK_ANOMALY), paths["rugged"])
    if not paths["flat"].exists():
        np.save(paths["flat"], np.ones((QUICK_ANOMALY, QUICK_ANOMALY), dtype=np.int64))
    return {k: str(v) for k, v in paths.items()}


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
RADIO_LABELS = effects.RADIO_LABELS


def sweep_texts(d: Design) -> dict[str, str]:
    """The three sweep files (TOML); ``experiments/validation/*.toml`` hold the full ones."""
    explore = (
        'name = "validation-exploration"\ncommand = "explore"\n'
        f"seeds = {d.explore_seeds}\ntimeout = {d.timeout}\n\n[fixed]\n"
        f"map = {toml_value(d.explore_map)}\nconnection_time = {d.connection_time}\n\n[grid]\n"
        '[grid]\nbody = ["grid", "physics"]\nstrategy = ["base", "rendezvous"]\n'
        f"robots = {toml_value(list(d.explore_robots))}\n"
    ).replace("[grid]\n[grid]\n", "[grid]\n")
    anomaly = (
        'name = "validation-anomaly"\ncommand = "anomaly"\n'
        f"seeds = {d.anomaly_seeds}\ntimeout = {d.timeout}\n\n[fixed]\n"
        f"steps = {d.anomaly_steps}\nrecord_tracks = false\n\n[grid]\n"
        'body = ["grid", "physics"]\n'
        f"map = {toml_value(list(d.anomaly_maps.values()))}\n"
        f"robots = {toml_value(list(d.anomaly_robots))}\nshare = [true, false]\n"
    )
    terrain = (
        'name = "validation-terrain"\ncommand = "explore"\n'
        f"seeds = {d.terrain_seeds}\ntimeout = {d.timeout}\n\n[fixed]\n"
        f'body = "physics"\nmap = {toml_value(d.terrain_map)}\n'
        f"connection_time = {d.connection_time}\n\n[grid]\n"
        f"robots = {toml_value(list(d.terrain_robots))}\n"
    )
    for sight, strategy in TERRAIN_CASES:
        terrain += (
            f"\n[[cases]]\nradio_line_of_sight = {toml_value(sight)}\n"
            f"strategy = {toml_value(strategy)}\n"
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


# ---------------------------------------------------------------------- tables of runs
def _p(rec: dict[str, Any], key: str) -> Any:
    return rec["params"][key]


def _index(records: list[dict[str, Any]], *keys: str) -> dict[tuple, dict[str, Any]]:
    return {(*(_p(r, k) for k in keys), r["seed"]): r for r in records}


def _mean_unique(rec: dict[str, Any]) -> float:
    return float(np.mean(rec["mean_unique_data"])) if rec["mean_unique_data"] else np.nan


def _peak_unique(rec: dict[str, Any]) -> float:
    peaks = rec.get("series", {}).get("max_unique_data") or [np.nan]
    return float(np.max(peaks))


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


def physics_rover_runs(
    recs: dict[str, list[dict[str, Any]]],
) -> list[tuple[str, dict[str, Any]]]:
    """Every distinct physics run of the exploration and terrain sweeps, (sweep, record): the
    terrain sweep's line-of-sight runs are the exploration sweep's physics runs (the same run
    keys), so they count once, under exploration."""
    out = [("exploration", r) for r in recs.get("exploration", []) if _p(r, "body") == "physics"]
    out += [
        ("terrain", r)
        for r in recs.get("terrain", [])
        if r["params"].get("radio_line_of_sight", True) is not True
    ]
    return out


class DeadEnds:
    """How many cells of a physics run's drivable map (passable, not keep-out: the map the
    brain plans over) reach the landing site only through a given cell. A stranded rover on a
    cell with cells behind it drove into a dead end through the only way in, and could not
    drive back out through it (the traversability map prices a cell the same both ways; a
    pocket entered downhill may not be left uphill). One drivable map per map and cell size."""

    def __init__(self) -> None:
        self._maps: dict[tuple, tuple[Any, np.ndarray, int, np.ndarray]] = {}

    def behind(self, params: dict[str, Any], seed: int, cell: tuple[int, int]) -> int:
        from marsbullet.bodies.physics.checks import default_urdf
        from marsbullet.brain.planner import Planner
        from marsbullet.core.config import validate
        from marsbullet.core.seeding import Streams
        from marsbullet.missions.exploration import Params, build_terrain
        from marsbullet.terrain.heightfield import HeightfieldConfig
        from marsbullet.terrain.rover import read_rover_urdf
        from marsbullet.terrain.traversability import TraversabilityMap

        p = validate(Params, dict(params))
        key = (p.map, tuple(p.size) if p.map == "random" else None, p.cell_size)
        key += (seed,) if p.map == "random" else ()
        if key not in self._maps:
            terrain = build_terrain(p, Streams(seed))
            trav = TraversabilityMap.from_terrain(
                terrain, HeightfieldConfig(cell_size=p.cell_size), read_rover_urdf(default_urdf())
            )
            drivable = (terrain.passable & ~trav.keep_out).reshape(-1)
            planner = Planner(terrain.hazard.shape, np.ones(drivable.size), "numpy")
            sx, sy = terrain.start_cell()
            start = sy * terrain.hazard.shape[1] + sx
            self._maps[key] = (planner, drivable, start, planner.reachable(start, drivable))
        planner, drivable, start, reach = self._maps[key]
        i = cell[1] * planner.width + cell[0]
        if not reach[i] or i == start:
            return 0
        cut = drivable.copy()
        cut[i] = False
        return int(np.count_nonzero(reach & ~planner.reachable(start, cut))) - 1


def lost_rovers(records: list[dict[str, Any]], sweep: str = "exploration") -> list[dict[str, Any]]:
    """Every physics rover of ``records`` (runs of ``sweep``) that left the mission, one row
    each: the run's sweep, radios, configuration and seed, and the body's loss record (cause,
    manoeuvre, hazard level...); for a stranded rover, the cells of the drivable map behind
    its cell (:class:`DeadEnds`; 0: its cell is no dead end's only way in)."""
    rows = []
    dead_ends = DeadEnds()
    for r in records:
        if _p(r, "body") != "physics":
            continue
        for loss in r.get("lost_rovers", []):
            stranded = loss.get("cause") == "stranded" and loss.get("cell")
            rows.append(
                {
                    "sweep": sweep,
                    "radios": RADIO_LABELS[r["params"].get("radio_line_of_sight", True)],
                    "strategy": _p(r, "strategy"),
                    "robots": _p(r, "robots"),
                    "seed": r["seed"],
                    **{k: loss.get(k) for k in ("robot", "cause", "manoeuvre", "hazard", "time")},
                    "cell": "{},{}".format(*loss["cell"]) if loss.get("cell") else "",
                    "fault": loss.get("fault", ""),
                    "peak_tilt_last_10s_deg": max(loss.get("tilt_deg") or [0.0]),
                    "dead_end_cells": dead_ends.behind(r["params"], r["seed"], loss["cell"])
                    if stranded
                    else "",
                }
            )
    return rows


def rover_summary(pairs: list[dict[str, Any]], records: list[dict[str, Any]]) -> dict[str, Any]:
    """The rover figures of the exploration runs: rovers driven and lost by cause, lone
    base-station runs completed, and the physics / grid moves-per-cell ratio over the pairs."""
    physics = [r for r in records if _p(r, "body") == "physics"]
    ratios, by_path = [], []
    for p in pairs:
        if not p["grid_moves_per_cell"]:
            continue
        ratios.append(p["physics_moves_per_cell"] / p["grid_moves_per_cell"])
        if p.get("grid_path_per_move"):  # against the grid's path (a diagonal is sqrt 2)
            by_path.append(ratios[-1] / p["grid_path_per_move"])
    lone = [p for p in pairs if p["strategy"] == "base" and p["robots"] == 1]
    return {
        "physics_runs": len(physics),
        "rovers": int(sum(_p(r, "robots") for r in physics)),
        "lost_by_cause": dict(
            sorted(Counter(row["cause"] for row in lost_rovers(records)).items())
        ),
        "lone_base_completed": f"{sum(p['physics_termination'] == 'completed' for p in lone)}"
        f" of {len(lone)}",
        "moves_ratio": _spread(ratios),
        "moves_ratio_vs_grid_path": _spread(by_path),
    }


def _spread(values: list[float]) -> dict[str, float | None]:
    """Median, min and max (None for no values), rounded for the summary."""
    if not values:
        return {"median": None, "min": None, "max": None}
    return {
        k: round(float(f(values)), 3)
        for k, f in (("median", np.median), ("min", np.min), ("max", np.max))
    }


def _ratio(a: float | None, b: float) -> float | None:
    return None if a is None or not b else round(float(a) / float(b), 3)


# ---------------------------------------------------------------------- the whole study
OLD_RULE = {
    "verdicts.csv": "verdicts_old_rule.csv",
    "terrain_verdicts.csv": "terrain_verdicts_old_rule.csv",
}


def keep_old_rule(out: Path) -> None:
    """Verdicts an earlier version wrote by the percentile-bootstrap rule are kept beside the
    new ones (``*_old_rule.csv``) the first time the plan's verdicts are written over them."""
    for name, old in OLD_RULE.items():
        path = out / name
        if path.is_file() and not path.read_text().strip():  # an old writer's empty table
            path.unlink()
        elif path.is_file() and "paired_difference" in path.read_text().split("\n", 1)[0]:
            if not (out / old).exists():
                path.rename(out / old)
            else:
                path.unlink()


def old_verdicts(out: Path) -> dict[str, str]:
    """finding -> verdict by the first (bootstrap) rule (empty when none were kept)."""
    import csv

    found = {}
    for old in OLD_RULE.values():
        if (out / old).is_file():
            with (out / old).open() as fh:
                found.update({r["finding"]: r["verdict"] for r in csv.DictReader(fh)})
    return found


def _previous_summary(out: Path) -> dict[str, Any]:
    try:
        return json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return {}


def _run_wall(out: Path) -> float | None:
    """The wall time of the passes that ran the folder's runs, from its earlier summary."""
    prev = _previous_summary(out)
    if "run_wall_s" in prev:
        return prev["run_wall_s"]
    return None if prev.get("report_only") else prev.get("wall_s")


def _passes(out: Path, seeds: int, wall: float, report_only: bool) -> list[dict[str, Any]]:
    """Every pass that ran runs into the folder (a study staged seed by seed, or resumed after
    an interruption, is several): seeds asked for, wall seconds, when it ended."""
    prev = _previous_summary(out)
    passes = list(prev.get("passes", []))
    if not passes and prev and not prev.get("report_only") and prev.get("wall_s") is not None:
        passes = [{"seeds": None, "wall_s": prev["wall_s"], "ended": None}]  # before passes
    if not report_only:
        ended = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        passes.append({"seeds": seeds, "wall_s": round(wall, 1), "ended": ended})
    return passes


def analyse(d: Design, rows: list[dict[str, Any]]) -> tuple[list, list[dict], list[dict]]:
    """(components with Holm-adjusted verdicts, one row per finding, completion rows)."""
    comps = adjust(effects.components(d, rows), plan.ALPHA)
    over = {c.finding: plan.finding(c.finding).over for c in comps}
    return comps, finding_rows(comps, over), effects.completion(rows)


def plan_version(out: Path) -> int:
    """The plan version the folder's runs were made under: its earlier summary's (1 when it
    has none: made before versions were recorded), the current one for a new folder."""
    try:
        prev = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return plan.VERSION
    return int(prev.get("plan_version", 1))


def write_analysis(
    out: Path, d: Design, rows: list[dict[str, Any]], post_hoc: bool = False, stage: str = ""
) -> tuple[list[str], str]:
    """The plan's outputs: runs.csv, verdicts.csv (per component), findings.csv,
    completion.csv, effects.png and analysis.md; returns (files, the Markdown). ``post_hoc``:
    the runs were made before the plan (every verdict table says so); ``stage``: the line
    the effects figure adds for a stage of the design."""
    keep_old_rule(out)
    comps, findings, completion = analyse(d, rows)
    effects.write_runs(rows, out / "runs.csv")
    report.write_csv([c.row() for c in comps], out / "verdicts.csv")
    report.write_csv(findings, out / "findings.csv")
    report.write_csv(completion, out / "completion.csv")
    report.effects_figure(comps, out / "effects.png", stage)
    maps = _relative_paths(asdict(d), out)  # the one-map note names the design's maps
    link = report.many_maps_link(out)
    md = "\n".join(
        [
            report.findings_markdown(findings, old_verdicts(out), post_hoc, maps, link),
            components_markdown(
                comps, "Every component: both sides, 95 % t intervals", post_hoc=post_hoc
            )
            + report.one_map_note(maps, link),
            report.completion_markdown(completion),
        ]
    )
    (out / "analysis.md").write_text(md)
    files = ["runs.csv", "verdicts.csv", "findings.csv", "completion.csv", "effects.png"]
    return [*files, "analysis.md"], md


def restate(out: Path, d: Design) -> list[str]:
    """``--report-only`` on a reference folder without its stores: the plan's analysis from
    the committed outputs (``runs.csv``, or an older folder's ``exploration_pairs.csv``); the
    folder's other tables and figures, which need the raw records, stay as they are."""
    out.mkdir(parents=True, exist_ok=True)
    d = effects.design_of(d, out)
    # a staged folder's runs.csv lists the whole plan (the seeds not staged yet "not run")
    whole = whole_design(d, _previous_summary(out).get("plan_seeds") or {})
    plan_rows = effects.rows_from_outputs(whole, out, sweep_texts(whole))
    rows = stage_rows(d, plan_rows)
    version = plan_version(out)
    files, _ = write_analysis(out, d, rows, post_hoc=version < plan.VERSION)
    effects.write_runs(plan_rows, out / "runs.csv")
    if (out / "verdicts.md").is_file():  # the older report: its verdict tables named as such
        text = (out / "verdicts.md").read_text()
        mark = " (the first rule, percentile bootstrap; the plan's verdicts: analysis.md)"
        for title in (
            "### Paper findings: grid vs physics",
            "### Terrain and communication, physics body: radios needing line of sight (physics_*) "
            "vs range-only radios (T1-T3) or a range-only request link (T4) (grid_*)",
        ):
            if title + "\n" in text:
                text = text.replace(title + "\n", title + mark + "\n")
        (out / "verdicts.md").write_text(text)
    try:
        summary = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {"design": _relative_paths(asdict(d), out), "report_only": True}
    summary["runs_restated"] = {
        s: sum(r["sweep"] == s and r["status"] == "ok" for r in rows)
        for s in ("exploration", "anomaly", "terrain")
    }
    summary["restated_from_outputs"] = True
    summary["claims"] = {f.key: f.claim for f in plan.FINDINGS}
    summary["plan_version"] = version
    summary["post_hoc"] = version < plan.VERSION
    summary["verdicts"] = {f["finding"]: f["verdict"] for f in analyse(d, rows)[1]}
    old = old_verdicts(out)
    if old:
        summary["verdicts_old_rule"] = old
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    from marsbullet.report.study_html import build_study_html

    build_study_html(out)
    return [*files, "summary.json", "index.html"]


def whole_design(d: Design, planned: Design | dict[str, int]) -> Design:
    """``d`` (the runs a folder's design makes: a stage, or the whole plan) at the plan's
    seeds (``planned``: the plan's design, or a summary's ``plan_seeds``), where it has fewer:
    the design runs.csv lists, every run not staged yet ``not run``."""
    seeds = (
        planned
        if isinstance(planned, dict)
        else {k: getattr(planned, f"{k}_seeds") for k in ("explore", "anomaly", "terrain")}
    )
    return replace(
        d,
        **{
            f"{k}_seeds": max(getattr(d, f"{k}_seeds"), int(seeds.get(k, 0)))
            for k in ("explore", "anomaly", "terrain")
        },
    )


def stage_in_stores(d: Design, out: Path) -> Design:
    """``d`` cut to the seeds the stores under ``out`` hold runs of (0 to the highest seed
    begun), for a folder whose first pass has not written its summary yet; ``d`` itself when
    the stores hold no run."""
    from marsbullet.sweep import ResultStore

    seeds = [
        int(c["seed"])
        for store in sorted((out / "stores").iterdir())
        if store.is_dir()
        for c in ResultStore(store).commits()
    ]
    if not seeds:
        return d
    n = max(seeds) + 1
    return replace(
        d,
        explore_seeds=min(n, d.explore_seeds),
        anomaly_seeds=min(n, d.anomaly_seeds),
        terrain_seeds=min(n, d.terrain_seeds),
    )


def stage_rows(d: Design, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The run rows of the seeds design ``d`` runs (its first seeds of each sweep)."""
    seeds = {"exploration": d.explore_seeds, "anomaly": d.anomaly_seeds}
    return [r for r in rows if int(r["seed"]) < seeds.get(r["sweep"], d.terrain_seeds)]


def reproduce(
    out: Path,
    quick: bool = False,
    workers: int = 2,
    backend: str = "local",
    scheduler: str | None = None,
    report_only: bool = False,
    seeds: int | None = None,
) -> list[str]:
    """Run (or resume) the study and write its tables and figures to ``out``;
    ``report_only``: write them from the runs finished so far, running nothing (a folder
    without stores: :func:`restate` from its committed outputs). ``seeds``: run only the
    design's first ``seeds`` seeds (a stage; a later pass with more seeds resumes the same
    stores and runs only the seeds added), the analysis over those."""
    out.mkdir(parents=True, exist_ok=True)
    d = planned = design(quick, out)
    if seeds is not None and not report_only:
        d = replace(
            d,
            explore_seeds=min(seeds, d.explore_seeds),
            anomaly_seeds=min(seeds, d.anomaly_seeds),
            terrain_seeds=min(seeds, d.terrain_seeds),
        )
    if report_only and not (out / "stores").exists():
        return restate(out, d)
    if report_only and "design" not in _previous_summary(out):
        d = stage_in_stores(d, out)  # a first pass still running: the seeds it has begun
    elif report_only:  # the runs as they were designed (a folder's summary says how)
        d = effects.design_of(d, out)
    version = plan_version(out)  # before this pass writes its summary
    t0 = time.perf_counter()
    recs = run_sweeps(d, out, workers, backend, scheduler, run=not report_only)
    wall = time.perf_counter() - t0
    # every run of the plan's design, the seeds not staged yet "not run"; the analysis is of
    # the seeds this folder's design (a stage) ran
    whole = whole_design(d, planned)
    found = effects.design_commits(whole, out, sweep_texts(whole), STORE)
    plan_rows = effects.design_rows(whole, found)
    rows = stage_rows(d, plan_rows)
    n = d.explore_seeds
    stage = (
        f"a stage of the design: {'seed 0' if n == 1 else f'seeds 0-{n - 1}'} of the plan's "
        f"{whole.explore_seeds}"
        if n < whole.explore_seeds
        else ""
    )
    files, analysis_md = write_analysis(out, d, rows, version < plan.VERSION, stage)
    effects.write_runs(plan_rows, out / "runs.csv")  # over write_analysis's: the whole plan
    for part, part_table in effects.part_rows(found, effects.map_labels(whole)).items():
        report.write_csv(part_table, out / f"{part}_runs.csv")
        files.append(f"{part}_runs.csv")

    t_rows = terrain_rows(recs["terrain"])
    report.write_csv(t_rows, out / "terrain_comm.csv")
    pairs = exploration_pairs(recs["exploration"])
    report.write_csv(pairs, out / "exploration_pairs.csv")
    # every rover lost from a physics run of exploration or terrain, each run once
    runs_by_sweep = physics_rover_runs(recs)
    losses = [
        row
        for name in ("exploration", "terrain")
        for row in lost_rovers([r for s, r in runs_by_sweep if s == name], name)
    ]
    report.write_csv(losses, out / "lost_rovers.csv")
    rovers = rover_summary(pairs, recs["exploration"])
    md = [
        f"# Paired validation: grid vs physics ({'quick' if quick else 'full'} design)\n",
        analysis_md,
        report.pairs_markdown(pairs),
        report.rovers_markdown(rovers, losses),
        report.terrain_markdown(t_rows),
    ]
    (out / "verdicts.md").write_text("\n".join(md))
    files += ["verdicts.md", "terrain_comm.csv", "exploration_pairs.csv", "lost_rovers.csv"]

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
    passes = _passes(out, d.explore_seeds, wall, report_only)
    summary = {
        "design": _relative_paths(asdict(d), out),
        "runs_ok": {k: len(v) for k, v in recs.items()},
        "report_only": report_only,
        "physics_exploration_terminations": dict(
            sorted(Counter(p["physics_termination"] for p in pairs).items())
        ),
        "rovers": rovers,
        "wall_s": round(wall, 1),
        # the runs' own wall time: a report-only pass keeps the one of the pass that ran them
        "run_wall_s": round(sum(p["wall_s"] for p in passes), 1) if passes else _run_wall(out),
        "passes": passes,
        "plan_seeds": {
            k: getattr(planned, f"{k}_seeds") for k in ("explore", "anomaly", "terrain")
        },
        "physics_run_wall_s": {
            "median": round(float(np.median(physics_wall)), 2) if physics_wall else None,
            "max": round(float(np.max(physics_wall)), 2) if physics_wall else None,
        },
        "verdicts": {f["finding"]: f["verdict"] for f in analyse(d, rows)[1]},
        "plan_version": version,
        "post_hoc": version < plan.VERSION,
        "claims": {f.key: f.claim for f in plan.FINDINGS},
        "runs": {
            s: dict(Counter(r["status"] for r in rows if r["sweep"] == s))
            for s in ("exploration", "anomaly", "terrain")
        },
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    files.append("summary.json")
    from marsbullet.report.study_html import build_study_html

    build_study_html(out)  # the page a user opens: effects first, the tables folded
    files.append("index.html")
    return files
