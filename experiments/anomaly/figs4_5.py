"""Reproduce the paper's Figs 3–5 (dust-devil characterisation).

    python -m experiments.anomaly.figs4_5 --out results/anomaly/figs4_5

20 runs (seeds 0–19) × {2, 5} robots × {shared, not shared} with ``extended_gradients`` on the
paper field (S = 25 kV·m, line factor 5: the documented default regime). Writes

* ``figs4_5.png`` — distance and strength error over 100 steps, median and IQR bands;
* ``figs4_5.csv`` — the bands (group, metric, step, median, q25, q75, n);
* ``runs.csv`` — one row per run (final errors, devil position);
* ``fig3_single_run.png`` — field, tracks and predictions at steps 0, 50, 99 (2 robots, shared);
* ``summary.json`` — medians at a few steps per group, and the parameters used.

``--set KEY=JSON`` changes a parameter for every run (e.g. ``--set strength=25`` for the other
regime, where every noise-free line ends on the source).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from experiments.anomaly.common import base_parser, log, overrides, run_groups, write_json
from marsbullet.report.anomaly import (
    band_rows,
    bands,
    figure_4_5,
    figure_single_run,
    series,
    write_csv,
)
from marsbullet.runs import get_command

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


def main(argv: list[str] | None = None) -> int:
    parser = base_parser(__doc__.splitlines()[1], "results/anomaly/figs4_5")
    parser.add_argument("--single-seed", type=int, default=0, help="seed of the Fig 3 run")
    args = parser.parse_args(argv)
    extra = overrides(args.set)
    seeds = list(range(args.first_seed, args.first_seed + args.runs))
    groups = run_groups(configs(extra), seeds, args.workers, desc="figs 4-5")
    out = args.out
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
        {"robots": 2, "share": True, **extra, "record_tracks": True}, args.single_seed
    )
    figure_single_run(single, out / "fig3_single_run.png")
    params = get_command("anomaly").params({"robots": 2, **extra}).model_dump(mode="json")
    write_json(
        {"seeds": seeds, "params": params, "median_by_step": summarise(groups)},
        out / "summary.json",
    )
    log(f"wrote {out}/figs4_5.png, figs4_5.csv, runs.csv, fig3_single_run.png, summary.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
