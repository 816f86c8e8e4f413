"""The study beyond the paper: line-length regime, a second estimator, moving and several devils.

    python -m experiments.anomaly.study --out results/anomaly/study [--only moving,multi]

Sections (each writes PNG + CSV into ``--out``):

* ``regime`` — the other line-length regime: S = 25 V·m with factor 5, where every noise-free
  line ends on the source (docs/anomaly.md); Figs 4–5 layout (``regime_matched.png``).
* ``estimators`` — ``extended_gradients`` vs nonlinear least squares (``nls``) on the paper
  field with an ideal mill, the paper field with a realistic mill (sigma 7 V/m, offset ±30 V/m)
  and the physical image-charge field with the same mill; 2 and 5 robots, shared.
* ``moving`` — devils translating at 0–5 m/s (rovers 0.2 m/s: one 1 m cell per 5 s step);
  ``extended_gradients`` vs ``nls`` vs ``nls_moving`` (constant-velocity model); 5 robots shared.
* ``moving_physical`` — the same on the physical field through a realistic mill (sigma 7 V/m,
  offset ±30 V/m): noise-free paper readings let a matched model fit exactly at any range.
* ``multi`` — 1, 2 and 3 devils at once, errors against the nearest devil; 5 robots.

``--runs`` sets runs per configuration (default 20; the moving section uses half of it, its NLS
runs being the slowest).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from experiments.anomaly.common import base_parser, log, overrides, run_groups, write_json
from marsbullet.report.anomaly import (
    band_rows,
    figure_4_5,
    figure_panels,
    figure_versus,
    series,
    write_csv,
)

SECTIONS = ("regime", "estimators", "moving", "moving_physical", "multi")
COLOURS = {
    "extended_gradients": "tab:blue",
    "nls": "tab:green",
    "nls_moving": "tab:purple",
    "extended_gradients, not shared": "tab:red",
}
MILL = {"mill_sigma": 7.0, "mill_offset": 30.0}
SETTINGS = {
    "paper field, ideal mill": {"field": "paper"},
    "paper field, mill 7 V/m + offset 30 V/m": {"field": "paper", **MILL},
    "physical field, mill 7 V/m + offset 30 V/m": {"field": "physical", **MILL},
}
SPEEDS = (0.0, 0.1, 0.2, 1.0, 5.0)
DEVIL_COUNTS = (1, 2, 3)


def _seeds(args, factor: float = 1.0) -> list[int]:
    n = max(2, round(args.runs * factor))
    return list(range(args.first_seed, args.first_seed + n))


def regime(args, extra, out: Path) -> dict[str, Any]:
    cfg = {
        (n, share): {
            "robots": n,
            "share": share,
            "strength": 25.0,
            "record_tracks": False,
            **extra,
        }
        for n in (2, 5)
        for share in (True, False)
    }
    groups = run_groups(cfg, _seeds(args), args.workers, desc="regime")
    figure_4_5(
        groups,
        out / "regime_matched.png",
        suptitle="matched regime: S = 25 V·m, line factor 5 (every noise-free line ends on "
        "the source); median and IQR",
    )
    rows = band_rows(
        {f"{n} robots, {'shared' if s else 'not shared'}": v for (n, s), v in groups.items()},
        ["distance_error", "strength_error"],
    )
    write_csv(rows, out / "regime_matched.csv")
    return {"final_distance_median": _final_medians(groups)}


def estimators(args, extra, out: Path) -> dict[str, Any]:
    cfg = {
        (setting, n, est): {
            "robots": n,
            "share": True,
            "estimator": est,
            "record_tracks": False,
            **over,
            **extra,
        }
        for setting, over in SETTINGS.items()
        for n in (2, 5)
        for est in ("extended_gradients", "nls")
    }
    groups = run_groups(cfg, _seeds(args), args.workers, desc="estimators")
    for key, ylabel, name, log_y in (
        ("distance_error", "distance error [m]", "estimators_distance", False),
        ("relative_strength_error", "|S_pred - S| / S", "estimators_strength", True),
    ):
        panels = []
        for setting in SETTINGS:
            for n in (2, 5):
                panels.append(
                    {
                        "title": f"{setting}, {n} robots shared",
                        "key": key,
                        "ylabel": ylabel,
                        "log": log_y,
                        "groups": {
                            est: (groups[(setting, n, est)], COLOURS[est])
                            for est in ("extended_gradients", "nls")
                            if np.isfinite(series(groups[(setting, n, est)], key)).any()
                        },
                    }
                )
        figure_panels(panels, out / f"{name}.png", suptitle=f"{key}: median and IQR")
    rows = band_rows(
        {f"{s} | {n} robots | {e}": v for (s, n, e), v in groups.items()},
        ["distance_error", "strength_error", "relative_strength_error"],
    )
    write_csv(rows, out / "estimators.csv")
    return {"final_distance_median": _final_medians(groups)}


def _tail_error(records, last: int = 20) -> np.ndarray:
    d = series(records, "distance_error")[:, -last:]
    with np.errstate(all="ignore"):
        return np.array([np.nanmedian(r) if np.isfinite(r).any() else np.nan for r in d])


def moving(args, extra, out: Path, tag: str = "moving", setting: dict | None = None) -> dict:
    setting = setting or {}
    ests = ("extended_gradients", "nls", "nls_moving")
    cfg = {
        (v, est): {
            "robots": 5,
            "share": True,
            "estimator": est,
            "moving": v,
            "record_tracks": False,
            **setting,
            **extra,
        }
        for v in SPEEDS
        for est in ests
    }
    groups = run_groups(cfg, _seeds(args, 0.5), args.workers, desc=tag)
    figure_versus(
        SPEEDS,
        {est: ([_tail_error(groups[(v, est)]) for v in SPEEDS], COLOURS[est]) for est in ests},
        out / f"{tag}_vs_speed.png",
        "dust devil speed [m/s] (rovers: 0.2 m/s)",
        "distance error, median of last 20 steps [m]",
        f"{tag}: 5 robots shared, median and IQR over runs (floor 1 mm)",
        logx=True,
        logy=True,
    )
    panels = [
        {
            "title": f"{tag}: devil at {v} m/s, 5 robots shared",
            "key": "distance_error",
            "ylabel": "distance error [m]",
            "log": True,
            "groups": {est: (groups[(v, est)], COLOURS[est]) for est in ests},
        }
        for v in SPEEDS[1:]
    ]
    figure_panels(panels, out / f"{tag}_time.png", suptitle=f"{tag}: median and IQR")
    rows = []
    for (v, est), records in groups.items():
        for r, tail in zip(records, _tail_error(records), strict=True):
            rows.append(
                {
                    "speed": v,
                    "estimator": est,
                    "seed": r["seed"],
                    "tail_distance_error": "" if not np.isfinite(tail) else f"{tail:.6g}",
                }
            )
    write_csv(rows, out / f"{tag}.csv")
    write_csv(
        band_rows({f"{v} m/s | {e}": g for (v, e), g in groups.items()}, ["distance_error"]),
        out / f"{tag}_bands.csv",
    )
    return {
        "tail_distance_median": {
            f"{v} m/s | {e}": _nanmedian(_tail_error(g)) for (v, e), g in groups.items()
        }
    }


def moving_physical(args, extra, out: Path) -> dict[str, Any]:
    """The moving study on the physical field read through a realistic mill."""
    return moving(args, extra, out, "moving_physical", {"field": "physical", **MILL})


def multi(args, extra, out: Path) -> dict[str, Any]:
    variants = {
        "extended_gradients": {"estimator": "extended_gradients", "share": True},
        "extended_gradients, not shared": {"estimator": "extended_gradients", "share": False},
        "nls": {"estimator": "nls", "share": True},
    }
    cfg = {
        (k, name): {"robots": 5, "devils": k, "record_tracks": False, **over, **extra}
        for k in DEVIL_COUNTS
        for name, over in variants.items()
    }
    groups = run_groups(cfg, _seeds(args), args.workers, desc="multi")
    panels = [
        {
            "title": f"{k} devil(s), 5 robots: error to the nearest devil",
            "key": "distance_error",
            "ylabel": "distance error [m]",
            "groups": {name: (groups[(k, name)], COLOURS[name]) for name in variants},
        }
        for k in DEVIL_COUNTS
    ]
    figure_panels(panels, out / "multi.png", ncols=3, suptitle="several devils: median and IQR")
    write_csv(
        band_rows(
            {f"{k} devils | {n}": g for (k, n), g in groups.items()},
            ["distance_error", "strength_error"],
        ),
        out / "multi.csv",
    )
    return {"final_distance_median": _final_medians(groups)}


def _nanmedian(v: np.ndarray) -> float | None:
    v = np.asarray(v, float)
    return None if not np.isfinite(v).any() else round(float(np.nanmedian(v)), 3)


def _final_medians(groups) -> dict[str, float | None]:
    return {
        " | ".join(map(str, k)): _nanmedian(series(g, "distance_error")[:, -1])
        for k, g in groups.items()
    }


def main(argv: list[str] | None = None) -> int:
    parser = base_parser(__doc__.splitlines()[1], "results/anomaly/study")
    parser.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections")
    args = parser.parse_args(argv)
    extra = overrides(args.set)
    chosen = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = set(chosen) - set(SECTIONS)
    if unknown:
        parser.error(f"--only: unknown section(s) {sorted(unknown)}; known: {SECTIONS}")
    # Sections run separately add to the same summary rather than replacing it.
    existing = args.out / "summary.json"
    summary = json.loads(existing.read_text()) if existing.exists() else {}
    for name in chosen:
        log(f"study section {name} ...")
        summary[name] = globals()[name](args, extra, args.out)
        write_json(summary, args.out / "summary.json")
    log(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
