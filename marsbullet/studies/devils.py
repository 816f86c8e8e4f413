"""Dust devils as they are: passing at 5-20 m/s, several at once, a sol-long campaign.

``marsbullet reproduce devils [--quick]`` runs (physical field, mill sigma 7 V/m, offsets
uniform in +-30 V/m, 5 robots; seeds 0..19, quick: 0..2):

* **single passes**: one devil at 5 or 20 m/s whose track passes within 50 m of the array's
  centre, heading within 30 degrees of the expected wind, for each formation (line, triangle,
  grid) with the array, and the paper's gradient chase (``nls_moving``) on the same devils;
* **two devils at once**: two passing at 5 m/s (array, grid formation), and two static ones
  placed at random (the gradient chase with the multi-source fit);
* **one static devil**: the multi-source fit against ``nls`` (gradient chase, same seeds);
* **the campaign**: sols of a 1 km x 1 km site with devils born at the Martian rate (1.3-3.4 per
  km^2 per sol), lifetimes, strengths and speeds drawn from Mars-like distributions over a 6 h
  daytime window, a 5-rover array (grid formation) at the site's centre listening; a devil
  outliving a listening event is joined into one track (``join_tracks``).

Writes ``runs.csv`` (one row per run and devil), ``targets.csv`` / ``targets.md`` (each figure
against its target), ``campaign_devils.csv``, figures (``campaign_tracks.png``,
``error_vs_speed.png``, ``detected_vs_distance.png``), ``summary.json`` and
``docs_block.md`` (the block of docs/anomaly.md).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.core.seeding import Streams
from marsbullet.episode.devils import closest_approach
from marsbullet.fields import DustDevil
from marsbullet.report import devils as report
from marsbullet.sweep import RunSpec
from marsbullet.sweep.runner import run_specs

#: Every run's field and mills (docs/anomaly.md: a realistic mill).
BASE = {
    "field": "physical",
    "mill_sigma": 7.0,
    "mill_offset": 30.0,
    "robots": 5,
    "record_tracks": False,
}
#: The passing runs' arena: 2 km across, so a devil is born 800 m from the array (below the
#: mills' noise) and passes whole; the rovers start 20 m from the centre.
ARENA = {"width": 2000, "height": 2000, "start_radius": 0.01}
CENTRE = (1000.0, 1000.0)
WIND_DEG = 0.0
SPEEDS = (5.0, 20.0)
FORMATIONS = ("line", "triangle", "grid")
T_CA = 300.0  # s: the array has formed by then (posts <= 50 m from the start circle)
BIRTH_DISTANCE = 800.0  # m


def passing(speed: float, heading_deg: float, miss: float, t_ca: float) -> dict[str, float]:
    """A devil placement whose track passes ``miss`` m left of CENTRE at ``t_ca``, born
    BIRTH_DISTANCE m before."""
    a = math.radians(heading_deg)
    u = np.array([math.cos(a), math.sin(a)])
    p_ca = np.array(CENTRE) + miss * np.array([-u[1], u[0]])
    lead = BIRTH_DISTANCE / speed
    x0 = p_ca - u * speed * lead
    return {
        "x": float(x0[0]),
        "y": float(x0[1]),
        "vx": float(speed * u[0]),
        "vy": float(speed * u[1]),
        "t_start": float(t_ca - lead),
    }


def single_pass(seed: int, speed: float) -> tuple[dict[str, float], int]:
    """Seed ``seed``'s devil (the same heading, miss and time at every speed) and the steps to
    run until it is BIRTH_DISTANCE m past."""
    rng = Streams(seed).rng("devil_pass")
    heading = WIND_DEG + float(rng.uniform(-30.0, 30.0))
    miss = float(rng.uniform(-50.0, 50.0))
    t_ca = T_CA + float(rng.uniform(0.0, 50.0))
    steps = math.ceil((t_ca + BIRTH_DISTANCE / speed) / 5.0)
    return passing(speed, heading, miss, t_ca), steps


def two_passes(seed: int, speed: float = 5.0) -> tuple[list[dict[str, float]], int]:
    """Two devils passing on either side of the centre within 20 s of each other."""
    rng = Streams(seed).rng("devil_pair")
    t1 = T_CA + float(rng.uniform(0.0, 50.0))
    t2 = t1 + float(rng.uniform(-20.0, 20.0))
    a = passing(speed, WIND_DEG + float(rng.uniform(-30, 30)), float(rng.uniform(-50, -10)), t1)
    b = passing(speed, WIND_DEG + float(rng.uniform(-30, 30)), float(rng.uniform(10, 50)), t2)
    steps = math.ceil((max(t1, t2) + BIRTH_DISTANCE / speed) / 5.0)
    return [a, b], steps


# ---------------------------------------------------------------------------- the campaign
#: The campaign's site and window: 1 km^2, 6 h of daytime (devils peak around midday).
SITE = 1000.0
WINDOW_S = 6 * 3600.0
RATE = (1.3, 3.4)  # devils per km^2 per sol (Hueso 2023; Toledo 2023)


def campaign_devils(seed: int, window: float = WINDOW_S) -> tuple[list[dict[str, float]], float]:
    """One sol's devils on the site: the rate uniform in RATE, a Poisson count over the window
    (the rate per sol taken to fall in the daytime window), births uniform in time and over
    the site; lifetime lognormal (median 3 min, s.d. of log 0.7, 30 s - 30 min), speed
    lognormal (median 5 m/s, 0.6, 1-21 m/s), heading the sol's wind (uniform) +- N(0, 20 deg),
    peak ground field lognormal (median 5 kV/m, 0.5, <= 15 kV/m). Returns (devils, wind deg)."""
    rng = Streams(seed).rng("campaign")
    rate = float(rng.uniform(*RATE)) * (SITE / 1000.0) ** 2 * window / WINDOW_S
    n = int(rng.poisson(rate))
    wind = float(rng.uniform(0.0, 360.0))
    out = []
    for _ in range(n):
        x, y = rng.uniform(0.0, SITE, 2)
        t0 = float(rng.uniform(0.0, window))
        life = float(np.clip(180.0 * math.exp(0.7 * rng.normal()), 30.0, 1800.0))
        speed = float(np.clip(5.0 * math.exp(0.6 * rng.normal()), 1.0, 21.0))
        heading = math.radians(wind + 20.0 * float(rng.normal()))
        e0 = float(min(5000.0 * math.exp(0.5 * rng.normal()), 15000.0))
        out.append(
            {
                "x": float(x),
                "y": float(y),
                "vx": speed * math.cos(heading),
                "vy": speed * math.sin(heading),
                "t_start": t0,
                "lifetime": life,
                "strength": e0,
            }
        )
    return out, wind


def designs(quick: bool) -> dict[str, Any]:
    """Seeds and sols of the full or quick study."""
    return {
        "seeds": list(range(3 if quick else 20)),
        "sols": list(range(3 if quick else 20)),
        "window_s": WINDOW_S,
    }


def specs(quick: bool) -> list[tuple[dict[str, Any], RunSpec]]:
    """Every run of the study: (what it is, its run spec)."""
    d = designs(quick)
    out: list[tuple[dict[str, Any], RunSpec]] = []
    array = {**BASE, **ARENA, "strategy": "array", "estimator": "passes", "wind_deg": WIND_DEG}
    chase = {**BASE, **ARENA, "estimator": "nls_moving"}
    for seed in d["seeds"]:
        for speed in SPEEDS:
            devil, steps = single_pass(seed, speed)
            for formation in FORMATIONS:
                p = {**array, "formation": formation, "devil_list": [devil], "steps": steps}
                out.append(
                    (
                        {"part": "single", "arm": formation, "speed": speed, "seed": seed},
                        RunSpec("anomaly", p, seed),
                    )
                )
            p = {**chase, "devil_list": [devil], "steps": steps}
            out.append(
                (
                    {"part": "single", "arm": "gradient chase", "speed": speed, "seed": seed},
                    RunSpec("anomaly", p, seed),
                )
            )
        pair, steps = two_passes(seed)
        p = {**array, "formation": "grid", "devil_list": pair, "steps": steps}
        out.append(
            (
                {"part": "pair", "arm": "grid", "speed": 5.0, "seed": seed},
                RunSpec("anomaly", p, seed),
            )
        )
        static = {**BASE, "share": True}
        out.append(
            (
                {"part": "static_pair", "arm": "multi", "speed": 0.0, "seed": seed},
                RunSpec("anomaly", {**static, "estimator": "multi", "devils": 2}, seed),
            )
        )
        for est in ("multi", "nls"):
            out.append(
                (
                    {"part": "static_one", "arm": est, "speed": 0.0, "seed": seed},
                    RunSpec("anomaly", {**static, "estimator": est}, seed),
                )
            )
    for sol in d["sols"]:
        devils, _wind = campaign_devils(sol, d["window_s"])
        p = {
            **BASE,
            "strategy": "array",
            "estimator": "passes",
            "formation": "grid",
            "width": int(SITE),
            "height": int(SITE),
            "start_radius": 0.02,
            "steps": int(d["window_s"] / 5.0),
            "devil_list": devils,
            # devils are born and die within the array's reach: fit each track's lifetime
            "track_lifetimes": True,
            # a devil outliving a listening event is one devil: join its events' tracks
            "join_tracks": True,
        }
        out.append(
            (
                {"part": "campaign", "arm": "grid", "speed": None, "seed": sol},
                RunSpec("anomaly", p, sol),
            )
        )
    return out


# ---------------------------------------------------------------------------- analysis
def _devils_of(record: dict) -> list[DustDevil]:
    out = []
    for d in record["devils"]:
        life = math.inf if d["lifetime"] is None else d["lifetime"]
        out.append(
            DustDevil(
                d["x"], d["y"], d["strength"], d["vx"], d["vy"], d["height"], d["t_start"], life
            )
        )
    return out


#: The columns of ``runs.csv`` (a row leaves out what its part does not measure).
ROW_COLUMNS = (
    "part", "arm", "speed", "seed", "devil", "devil_x", "devil_y", "devil_speed", "miss",
    "in_window", "found", "track_error", "speed_error", "heading_error_deg", "strength_error",
    "charge_error", "tracks_found", "false_detections",
)  # fmt: skip


def run_rows(tagged: Sequence[tuple[dict[str, Any], dict]]) -> list[dict[str, Any]]:
    """One row per run and true devil (:data:`ROW_COLUMNS`): what was found, its errors."""
    return [{c: row.get(c) for c in ROW_COLUMNS} for row in _rows(tagged)]


def _rows(tagged: Sequence[tuple[dict[str, Any], dict]]) -> list[dict[str, Any]]:
    rows = []
    for tag, r in tagged:
        base = {**tag, "seed": tag["seed"]}
        if "pass_scores" in r:
            scores = r["pass_scores"]
            n_false = len(scores["false_detections"])
            for s in scores["devils"]:
                rows.append(
                    {
                        **base,
                        **_pass_row(s),
                        "false_detections": n_false,
                        "tracks_found": scores["found"],
                    }
                )
        elif "source_scores" in r:
            sc = r["source_scores"]
            by = {p["devil"]: p for p in sc["pairs"]}
            for j, d in enumerate(r["devils"]):
                p = by.get(j)
                rows.append(
                    {
                        **base,
                        "devil": j,
                        "miss": None,
                        "found": p is not None,
                        "track_error": None if p is None else p["distance"],
                        "strength_error": None if p is None else p["relative_strength_error"],
                        "false_detections": len(sc["false_detections"]),
                        "tracks_found": sc["found"],
                        "devil_speed": 0.0,
                        "in_window": True,
                        "devil_x": d["x"],
                        "devil_y": d["y"],
                    }
                )
        else:
            rows.append({**base, **_chase_row(r)})
    return rows


def _pass_row(s: dict) -> dict[str, Any]:
    return {
        "devil": s["devil"],
        "miss": s["miss"],
        "devil_speed": s["speed"],
        "in_window": s["in_window"],
        "found": s["found"],
        "track_error": s.get("track_error"),
        "speed_error": s.get("speed_error"),
        "heading_error_deg": s.get("heading_error_deg"),
        "strength_error": s.get("strength_error"),
        "charge_error": s.get("charge_error"),
    }


def _chase_row(r: dict) -> dict[str, Any]:
    """The gradient chase scored as the array is: the robots' error at the devil's closest
    approach to the centre (the step nearest it), or the final error (static devils)."""
    devils = _devils_of(r)
    times = r["series"]["time"]
    if r["params"]["estimator"] == "nls_moving":
        t_ca = closest_approach(devils[0], CENTRE)
        k = int(np.argmin(np.abs(np.array(times) - t_ca)))
        err, found = r["distance_error"][k], r["distance_error"][k] is not None
    else:
        err, found = r["final_distance_error"], r["final_distance_error"] is not None
    rel = r["relative_strength_error"][-1] if r["relative_strength_error"] else None
    return {
        "devil": 0,
        "miss": None,
        "devil_speed": math.hypot(devils[0].vx, devils[0].vy),
        "in_window": True,
        "found": found,
        "track_error": err,
        "strength_error": rel,
    }


def reproduce(
    out: Path, quick: bool = False, workers: int = 2, docs: str | Path | None = None
) -> list[str]:
    """Run the study (or its quick design) and write its tables and figures to ``out``;
    ``docs``: also rewrite that page's block (:func:`docs_block`)."""
    out.mkdir(parents=True, exist_ok=True)
    tagged_specs = specs(quick)
    before = _previous_walls(out, quick)
    walls = {}
    resumed = 0
    tagged = []
    for part, name in ((False, "devils-targets"), (True, "devils-campaign")):
        chosen = [(tag, s) for tag, s in tagged_specs if (tag["part"] == "campaign") == part]
        t0 = time.perf_counter()
        # one resumable store: an interrupted study keeps its finished runs
        records, result = run_specs([s for _, s in chosen], out / "store", name, workers)
        key = "campaign" if part else "targets"
        # resumed runs ran in an earlier sitting: the wall is summed over the sittings
        took = time.perf_counter() - t0 if result.ran else 0.0  # reading back is not running
        walls[key] = round(took + (before.get(key, 0.0) if result.skipped else 0.0), 1)
        resumed += result.skipped
        tagged += [(tag, r) for (tag, _), r in zip(chosen, records, strict=True)]
    rows = run_rows(tagged)
    campaign = [(tag, r) for tag, r in tagged if tag["part"] == "campaign"]
    report.write_csv(rows, out / "runs.csv")
    targets = report.target_rows(rows)
    report.write_csv(targets, out / "targets.csv")
    camp_rows = [r for r in rows if r["part"] == "campaign"]
    report.write_csv(camp_rows, out / "campaign_devils.csv")
    report.figure_campaign_tracks(campaign[0][1] if campaign else None, out / "campaign_tracks.png")
    report.figure_error_vs_speed(camp_rows, out / "error_vs_speed.png")
    report.figure_detected_vs_distance(camp_rows, out / "detected_vs_distance.png")
    summary = {
        "quick": quick,
        "design": designs(quick),
        "runs": len(tagged),
        "wall_s": walls,
        "runs_resumed": resumed,  # finished in an earlier sitting: not in wall_s
        "workers": workers,
        "campaign_sols": len(campaign),
        "campaign_devils": len(camp_rows),
        "campaign_joined": sum(
            f.get("joined", 0) for _, r in campaign for f in r.get("pass_fits", [])
        ),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    md = report.docs_text(targets, camp_rows, summary, rows)
    (out / "targets.md").write_text(report.markdown_targets(targets) + "\n")
    (out / "docs_block.md").write_text(md)
    if docs is not None:
        from marsbullet.core.docblocks import write_block

        write_block(docs, docs_block(quick), md)
    return [
        "runs.csv",
        "targets.csv",
        "targets.md",
        "campaign_devils.csv",
        "campaign_tracks.png",
        "error_vs_speed.png",
        "detected_vs_distance.png",
        "summary.json",
        "docs_block.md",
    ]


def _previous_walls(out: Path, quick: bool) -> dict[str, float]:
    """The walls an earlier sitting of the same design wrote into ``out`` (empty if none)."""
    try:
        summary = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return {}
    if summary.get("design") != designs(quick):
        return {}
    return {k: float(v) for k, v in summary.get("wall_s", {}).items()}


def docs_block(quick: bool) -> str:
    """The name of the generated block of docs/anomaly.md the study's outputs fill."""
    return f"marsbullet reproduce devils{' --quick' if quick else ''}"
