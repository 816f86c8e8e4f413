"""The paper's anomaly study (Figs 3-5): 20 runs x {2, 5} robots x {shared, not shared} with
``extended_gradients`` on the paper field (S = 25 kV·m, line factor 5: the documented default
regime). ``marsbullet reproduce anomaly`` and ``python -m experiments.anomaly.figs4_5`` run it.

Writes ``figs4_5.png`` (distance and strength error over 100 steps, median and IQR bands),
``figs4_5.csv`` (the bands), ``runs.csv`` (one row per run), ``fig3_single_run.png`` (field,
tracks and predictions at steps 0, 50, 99; 2 robots, shared) and ``summary.json``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.report.anomaly import (
    band_rows,
    bands,
    figure_4_5,
    figure_single_run,
    series,
    write_csv,
)
from marsbullet.runs import get_command
from marsbullet.sweep import RunSpec, map_runs


def run_groups(
    configs: Mapping[Any, Mapping[str, Any]],
    seeds: Sequence[int],
    workers: int = 2,
    desc: str = "anomaly",
) -> dict[Any, list[dict[str, Any]]]:
    """Run every config (key -> params) for every seed; returns key -> records (seed order).

    The devil stream depends only on the seed, so seed k places the same devil(s) in every
    configuration: comparisons between configurations are paired.
    """
    command = get_command("anomaly")
    for params in configs.values():
        command.params(dict(params))  # fail fast on a bad configuration, before any run
    keys = list(configs)
    specs = [RunSpec("anomaly", dict(configs[k]), s) for k in keys for s in seeds]
    records = map_runs(specs, workers=workers, desc=desc)
    out: dict[Any, list[dict[str, Any]]] = {k: [] for k in keys}
    for spec_index, record in enumerate(records):
        out[keys[spec_index // len(seeds)]].append(record)
    return out


COUNTS = (2, 5)
SUMMARY_STEPS = (0, 5, 10, 25, 50, 75, 99)


def configs(extra: dict[str, Any]) -> dict[tuple[int, bool], dict[str, Any]]:
    return {
        (n, share): {"robots": n, "share": share, "record_tracks": False, **extra}
        for n in COUNTS
        for share in (True, False)
    }


def label(key: tuple[int, bool]) -> str:
    return f"{key[0]} robots, {'shared' if key[1] else 'not shared'}"


def summarise(groups: dict[tuple[int, bool], list[dict]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, records in groups.items():
        entry = {}
        for metric in ("distance_error", "strength_error", "team_distance_error"):
            b = bands(series(records, metric))
            steps = [s for s in SUMMARY_STEPS if s < len(b["median"])]
            entry[metric] = {
                str(s): None if not np.isfinite(b["median"][s]) else round(float(b["median"][s]), 3)
                for s in steps
            }
        out[label(key)] = entry
    return out


def reproduce_figs(
    out: Path,
    seeds: Sequence[int],
    workers: int = 2,
    extra: dict[str, Any] | None = None,
    single_seed: int = 0,
) -> list[str]:
    """Run the Figs 4-5 study and write its figures and tables to ``out``; returns file names."""
    extra = dict(extra or {})
    seeds = list(seeds)
    out.mkdir(parents=True, exist_ok=True)
    groups = run_groups(configs(extra), seeds, workers, desc="figs 4-5")
    units = groups[(2, True)][0]["strength_units"]
    regime = ", ".join(f"{k}={v}" for k, v in extra.items()) or "defaults"
    figure_4_5(
        groups,
        out / "figs4_5.png",
        suptitle=f"extended_gradients, paper field ({regime}); median and IQR over "
        f"{len(seeds)} runs",
        units=units,
    )
    write_csv(
        band_rows(
            {label(k): v for k, v in groups.items()},
            ["distance_error", "strength_error", "team_distance_error"],
        ),
        out / "figs4_5.csv",
    )
    rows = []
    for key, records in groups.items():
        for r in records:
            rows.append(
                {
                    "robots": key[0],
                    "share": key[1],
                    "seed": r["seed"],
                    "devil_x": r["devils"][0]["x"],
                    "devil_y": r["devils"][0]["y"],
                    "final_distance_error": r["final_distance_error"],
                    "final_strength_error": r["final_strength_error"],
                }
            )
    write_csv(rows, out / "runs.csv")
    single = get_command("anomaly").run(
        {"robots": 2, "share": True, **extra, "record_tracks": True}, single_seed
    )
    figure_single_run(single, out / "fig3_single_run.png")
    params = get_command("anomaly").params({"robots": 2, **extra}).model_dump(mode="json")
    write_json(
        {"seeds": seeds, "params": params, "median_by_step": summarise(groups)},
        out / "summary.json",
    )
    return ["figs4_5.png", "figs4_5.csv", "runs.csv", "fig3_single_run.png", "summary.json"]


def write_json(obj: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=1, sort_keys=True) + "\n")
