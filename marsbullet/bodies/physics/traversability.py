"""What a hazard level costs a rover, from the measured traversability trials (no PyBullet).

The measurements are a committed table, ``assets/terrain/hazard_costs.json``, written by
``marsbullet calibrate`` (:func:`calibrate`): per level, lanes of ``trials.hazard_trials``
cross a 12 m band (success rate and mean speed; docs/physics.md). The planner's cost of
entering one cell of level L is the expected time to cross it, in ticks (one tick: a cell at
cruise speed):

    cost(L) = v(1) / v(L) + (1 - p) / p * FAILURE_TICKS,   p = success(L) ** (1 / cells per band)

``p`` is the per-cell success (the band is 6 cells of 2 m); a failure costs the stuck watchdog's
time plus a re-plan (``FAILURE_TICKS``). Level 5 never crosses: it is impassable on both bodies.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from datetime import date
from functools import lru_cache
from pathlib import Path

from marsbullet.bodies.physics.control import MAX_SPEED, STUCK_TIME
from marsbullet.core.assets import asset_path
from marsbullet.core.docblocks import read_page, write_block
from marsbullet.core.errors import InputError

TABLE = "hazard_costs.json"  # under assets/terrain
CELL_SIZE = 2.0  # [m] the exploration cell the costs are per (HeightfieldConfig.exploration)
# a failed crossing: the watchdog's stuck time, in ticks, plus one tick to back off and re-plan
FAILURE_TICKS = STUCK_TIME / (CELL_SIZE / MAX_SPEED) + 1.0
LEVELS = (1, 2, 3, 4, 5)
LANES_PER_WORLD = 8  # lanes of one trial world (seeds 0, 1, ... for more)
BAND = 12  # [cells] of the trials' default 1 m cells: a 12 m band
MAX_LANES = 256


def table_path() -> Path:
    """The packaged cost table."""
    return asset_path("terrain", TABLE)


@lru_cache(maxsize=8)
def _load(path: str, stamp: tuple[int, int]) -> dict:
    """The table at ``path``, checked; ``stamp`` (mtime, size) keys the cache to its content."""
    try:
        table = json.loads(Path(path).read_text(encoding="utf-8"))
        levels = {int(k): v for k, v in table["levels"].items()}
        for level in (1, 2, 3, 4):
            success, speed = (
                float(levels[level]["success_rate"]),
                float(levels[level]["mean_speed"]),
            )
            if not (0.0 <= success <= 1.0 and 0.0 <= speed < 1e3):
                raise ValueError(f"level {level}: success {success}, speed {speed}")
        if not float(table["band_m"]) > 0:
            raise ValueError(f"band_m {table['band_m']}")
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InputError("cost table", f"{path}: {exc}") from None
    return {**table, "levels": levels}


def load_table(path: str | Path | None = None) -> dict:
    """The cost table (``levels`` keyed by int level); the packaged one by default."""
    p = Path(path) if path is not None else table_path()
    try:
        st = p.stat()
    except OSError as exc:
        raise InputError("cost table", f"{p}: {exc.strerror or exc}") from None
    return _load(str(p), (st.st_mtime_ns, st.st_size))


def crossing_terms(path: str | Path | None = None) -> tuple[tuple[float, float], ...]:
    """Per hazard level 1-4: (crossing time on level ground, failure risk), both in ticks of
    one 2 m cell at cruise speed; ``cost(L)`` is their sum. A level the table never saw
    crossed has no finite cost: InputError (re-measure with more lanes)."""
    return crossing_terms_of(load_table(path))


def crossing_terms_of(table: dict) -> tuple[tuple[float, float], ...]:
    """:func:`crossing_terms` of a table already read (levels keyed by int or str)."""
    levels = {int(k): v for k, v in table["levels"].items()}
    band_cells = float(table["band_m"]) / CELL_SIZE
    out = []
    for level in (1, 2, 3, 4):
        success, speed = float(levels[level]["success_rate"]), float(levels[level]["mean_speed"])
        if success <= 0.0 or speed <= 0.0:
            raise InputError("cost table", f"level {level} was never crossed: no finite cost")
        p = success ** (1.0 / band_cells)
        out.append((float(levels[1]["mean_speed"]) / speed, (1.0 - p) / p * FAILURE_TICKS))
    return tuple(out)


def hazard_costs(path: str | Path | None = None) -> tuple[float, float, float, float]:
    """A* cost per hazard level 1-4 for the physics body (rounded to 0.01)."""
    return tuple(round(t + r, 2) for t, r in crossing_terms(path))  # type: ignore[return-value]


def check_lanes(lanes: object) -> int:
    if not (isinstance(lanes, int) and not isinstance(lanes, bool) and 1 <= lanes <= MAX_LANES):
        raise InputError("--lanes", f"must be a whole number in 1..{MAX_LANES}, got {lanes}")
    return lanes


def calibrate(lanes: int = 16, progress: Callable[[str], None] | None = None) -> dict:
    """Re-run the hazard-level trials on the current default physics and return the table.

    ``lanes`` lanes per level, in worlds of at most ``LANES_PER_WORLD`` (seeds 0, 1, ...), each
    crossing a ``BAND``-cell band at the default ``HeightfieldConfig`` (1 m cells: 12 m)."""
    from marsbullet.bodies.physics.config import PhysicsConfig
    from marsbullet.bodies.physics.control import DriveLimits
    from marsbullet.bodies.physics.trials import hazard_trials
    from marsbullet.terrain.heightfield import HeightfieldConfig

    check_lanes(lanes)
    config, hf = PhysicsConfig(), HeightfieldConfig()
    split = [LANES_PER_WORLD] * (lanes // LANES_PER_WORLD)
    if lanes % LANES_PER_WORLD:
        split.append(lanes % LANES_PER_WORLD)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    levels = {}
    for level in LEVELS:
        t0 = time.perf_counter()
        runs = [
            hazard_trials(level, lanes=n, band=BAND, seed=s, config=config, heightfield=hf)
            for s, n in enumerate(split)
        ]
        trials = sum(r["trials"] for r in runs)
        crossed = sum(round(r["success_rate"] * r["trials"]) for r in runs)
        # mean speed over every crossing lane: the lane length over the mean time, i.e. the
        # crossing-weighted harmonic mean of the worlds' speeds (the length cancels)
        slowness = sum(
            round(r["success_rate"] * r["trials"]) / r["mean_speed"]
            for r in runs
            if r["mean_speed"] > 0
        )
        speed = crossed / slowness if crossed else 0.0
        statuses: dict[str, int] = {}
        for r in runs:
            for s in r["statuses"]:
                statuses[str(s)] = statuses.get(str(s), 0) + 1
        levels[level] = {
            "trials": trials,
            "crossed": crossed,
            "success_rate": round(crossed / trials, 4),
            "mean_speed": round(speed, 4),
            "peak_tilt_deg": round(
                sum(r["mean_peak_tilt_deg"] * r["trials"] for r in runs) / trials, 2
            ),
            "statuses": statuses,
            "runs": [
                {
                    "seed": s,
                    "lanes": r["trials"],
                    "success_rate": r["success_rate"],
                    "mean_speed": round(r["mean_speed"], 5),
                    "peak_tilt_deg": round(r["mean_peak_tilt_deg"], 3),
                }
                for s, r in enumerate(runs)
            ],
        }
        if progress:
            row = levels[level]
            progress(
                f"level {level}: {crossed}/{trials} crossed, {row['mean_speed']:.4f} m/s, "
                f"peak tilt {row['peak_tilt_deg']:.1f} deg ({time.perf_counter() - t0:.0f} s)"
            )
    physics = {k: v for k, v in dataclasses.asdict(config).items() if k not in ("gui", "renderer")}
    heightfield = {k: v for k, v in dataclasses.asdict(hf).items() if k != "relief"}
    return {
        "what": "hazard-level traversability trials: the physics body's planner costs "
        "(marsbullet/bodies/physics/traversability.py, docs/physics.md)",
        "command": f"marsbullet calibrate --lanes {lanes}",
        "date": date.today().isoformat(),
        "wall_time_s": round(time.perf_counter() - wall0, 1),
        "cpu_time_s": round(time.process_time() - cpu0, 1),
        "lanes": lanes,
        "lanes_per_world": split,
        "seeds": list(range(len(split))),
        "band_cells": BAND,
        "band_m": BAND * hf.cell_size,
        "time_factor": 3.0,
        "urdf": "rover.urdf",
        "drive_limits": dataclasses.asdict(DriveLimits()),
        "physics": physics,
        "heightfield": heightfield,
        "levels": {str(k): v for k, v in levels.items()},
    }


def format_table(table: dict) -> str:
    """The table as text: one row per level with the cost it gives."""
    lines = ["level  crossed  success  speed [m/s]  peak tilt [deg]  cost [ticks]"]
    costs = {}
    if all(table["levels"][str(k)]["crossed"] > 0 for k in (1, 2, 3, 4)):
        terms = crossing_terms_of(table)
        costs = {k: t + r for k, (t, r) in zip((1, 2, 3, 4), terms, strict=True)}
    for k in LEVELS:
        row = table["levels"][str(k)]
        cost = f"{costs[k]:.2f}" if k in costs else ("inf" if k == 5 else "-")
        lines.append(
            f"{k:>5}  {row['crossed']:>3}/{row['trials']:<4} {100 * row['success_rate']:6.1f} %"
            f"  {row['mean_speed']:11.4f}  {row['peak_tilt_deg']:15.1f}  {cost:>12}"
        )
    lines.append(
        f"lanes a level: {table['lanes']}, band {table['band_m']:g} m; "
        f"{table['wall_time_s']:.0f} s wall, {table['cpu_time_s']:.0f} s CPU"
    )
    return "\n".join(lines)


SURFACES = {
    1: "relief only",
    2: "bumps, 2 cm s.d.",
    3: "bumps, 4 cm s.d. (peaks ~12 cm)",
    4: "bumps, 6 cm s.d. (peaks ~18 cm, above the 0.10 m chassis clearance)",
    5: "boulder block 0.8 m (+ up to 0.2 m) high, walls >= 58 deg",
}
DOCS_WHO = "marsbullet calibrate --docs"  # the markers of its block in docs/physics.md


def docs_block(table: dict) -> str:
    """The hazard-level table of docs/physics.md, from a cost table (between the markers)."""
    table = {**table, "levels": {str(k): v for k, v in table["levels"].items()}}
    costs = {k: t + r for k, (t, r) in zip((1, 2, 3, 4), crossing_terms_of(table), strict=True)}
    rows = [
        "| level | surface | measured: success, speed, peak chassis tilt | planner cost |",
        "|---|---|---|---|",
    ]
    for k in LEVELS:
        row = table["levels"][str(k)]
        statuses = ", ".join(f"{n} {s}" for s, n in sorted(row["statuses"].items()))
        measured = (
            f"{100 * row['success_rate']:.1f} % ({row['crossed']}/{row['trials']}), "
            f"{row['mean_speed']:.3f} m/s, {row['peak_tilt_deg']:.1f}° ({statuses})"
        )
        cost = f"{costs[k]:.2f}" if k in costs else "impassable"
        rows.append(f"| {k} | {SURFACES[k]} | {measured} | {cost} |")
    rows.append(
        f"\n`{table['command']}`, {table['date']}: {table['lanes']} lanes a level, "
        f"{table['wall_time_s']:.0f} s wall, {table['cpu_time_s']:.0f} s CPU "
        f"(`assets/terrain/hazard_costs.json`)."
    )
    return "\n".join(rows)


def check_docs(path: str | Path) -> str:
    """The text of a page with the generated block (checked before a calibration starts)."""
    return read_page(path, DOCS_WHO)


def write_docs(table: dict, path: str | Path) -> None:
    """Replace the generated block of ``path`` (docs/physics.md) with ``docs_block(table)``."""
    write_block(path, DOCS_WHO, docs_block(table))


def write_table(table: dict, path: str | Path) -> None:
    from marsbullet.core.paths import atomic_write

    atomic_write(path, (json.dumps(table, indent=1) + "\n").encode("utf-8"))
    _load.cache_clear()


__all__ = [
    "FAILURE_TICKS",
    "calibrate",
    "crossing_terms",
    "format_table",
    "hazard_costs",
    "load_table",
    "table_path",
    "write_table",
]
