"""Physics-body benchmark: raw stepSimulation vs the full world step (not a timed test).

    python benchmarks/bench_physics.py              # rover-count table (1, 2, 5, 10) + map sizes
    python benchmarks/bench_physics.py --hazard-table   # traversability per hazard level
    python benchmarks/bench_physics.py --settings       # dt / solver-iteration trade-off
    python benchmarks/bench_physics.py --memory         # peak RSS per scene + leak check
    python benchmarks/bench_physics.py --breakdown      # overhead per feature, 5 rovers
    python benchmarks/bench_physics.py --knobs          # speed AND accuracy per physics knob
    python benchmarks/bench_physics.py --guards         # the accuracy guards per lever
    python benchmarks/bench_physics.py --quick-study DIR  # a --quick study vs its reference
    python benchmarks/bench_physics.py --cost RUN...     # the cost account of whole runs
    python benchmarks/bench_physics.py --states         # CPU per rover-period per state
    python benchmarks/bench_physics.py --json           # everything as one JSON object

Scene: the canonical 100x100 rugged map at 1 m cells, rovers spawned around the cleared
landing site, each following a 4 m-radius loop (re-issued if it stops). "raw" steps only
``stepSimulation`` with the wheels held at a constant speed; "full" is ``world.step()`` with
pure-pursuit control, watchdogs, odometry noise and a 20 Hz field mill on a dust-devil field,
plus what a supervisor would poll: line-of-sight cell sensing (radius 3) whenever a rover
enters a new cell, both radios for every pair once per simulated second, and one
bandwidth-limited exchange in progress (its link checked every control step).

Times are CPU seconds (``process_time``), medians over ``--repeats`` runs, each run in a fresh
world; real-time factor = simulated seconds / CPU seconds. "overhead" is the CPU spent outside
``stepSimulation`` within the same full run, over the CPU spent inside it
(``world.physics_cpu``); "vs raw scene" compares the full run with the raw run instead.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import statistics
import sys
import time
from pathlib import Path

from marsbullet.bodies.physics import (
    DRIVING,
    LONG_RANGE,
    SHORT_RANGE,
    MillSpec,
    OdometryNoise,
    PhysicsConfig,
    PhysicsWorld,
)
from marsbullet.bodies.physics.config import LEVERS_OFF
from marsbullet.bodies.physics.trials import (
    hazard_trials,
    parked_drift,
    sloped_park_cell,
    straight_drive,
    turn_on_the_spot,
)
from marsbullet.core.seeding import Streams
from marsbullet.fields import DustDevil, make_field
from marsbullet.terrain.heightfield import HeightfieldConfig
from marsbullet.terrain.maps import generate_rugged, load_map


def log(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def spawn_cells(terrain, n: int) -> list[tuple[int, int]]:
    """n passable cells on a ring around the centre, >= 3 cells apart."""
    h, w = terrain.shape
    cx, cy = w // 2, h // 2
    cells: list[tuple[int, int]] = [(cx, cy)]
    radius = 5
    while len(cells) < n:
        for k in range(64):
            a = 2 * math.pi * k / 64
            c = (round(cx + radius * math.cos(a)), round(cy + radius * math.sin(a)))
            if (
                0 <= c[0] < w
                and 0 <= c[1] < h
                and terrain.hazard[c[1], c[0]] <= 2
                and all(math.dist(c, o) >= 3 for o in cells)
            ):
                cells.append(c)
                if len(cells) == n:
                    break
        radius += 3
    return cells[:n]


def loop(world, rover, radius: float = 4.0) -> list[tuple[float, float]]:
    x, y = rover.pose.xy
    w, h = world.frame.extent
    pts = []
    for k in range(1, 13):
        a = 2 * math.pi * k / 12
        pts.append(
            (
                min(max(x + radius * math.sin(a), 0.5), w - 0.5),
                min(max(y + radius * (1 - math.cos(a)), 0.5), h - 0.5),
            )
        )
    return pts


FULL = {"mill_rate": 20.0, "odometry": True, "poll": True}


def build(terrain, n, config, hf, seed, features=None):
    f = FULL if features is None else features
    field = None
    if f["mill_rate"]:
        field = make_field("paper", [DustDevil(x=60.0, y=55.0, strength=25_000.0)])
    world = PhysicsWorld(terrain, config, seed=seed, heightfield=hf, field=field)
    noise = OdometryNoise() if f["odometry"] else None
    mill = MillSpec(rate=f["mill_rate"]) if f["mill_rate"] else None
    rovers = [world.add_rover(c, odometry_noise=noise, mill=mill) for c in spawn_cells(terrain, n)]
    world.settle(1.0)
    return world, rovers


def measure_raw(terrain, n, config, hf, sim_seconds, seed=0) -> float:
    world, rovers = build(terrain, n, config, hf, seed)
    with world:
        c = world.client
        for r in rovers:  # a gentle constant arc: same contact load as driving
            c.setJointMotorControlArray(
                r.body,
                r._wheels,
                c.VELOCITY_CONTROL,
                targetVelocities=[2.0] * r._n_left + [1.6] * (len(r._wheels) - r._n_left),
                forces=r._forces,
            )
        steps = round(sim_seconds / config.physics_dt)
        step = c.stepSimulation
        t0 = time.process_time()
        for _ in range(steps):
            step()
        return time.process_time() - t0


def measure_full(terrain, n, config, hf, sim_seconds, seed=0, features=None):
    features = FULL if features is None else features
    poll = features["poll"]
    world, rovers = build(terrain, n, config, hf, seed, features)
    with world:
        world.physics_cpu = 0.0  # count only the measured window
        for r in rovers:
            r.follow(loop(world, r))
        pairs = [(a, b) for i, a in enumerate(rovers) for b in rovers[i + 1 :]]
        if len(rovers) >= 2 and poll:
            world.exchange(rovers[0], rovers[1], SHORT_RANGE, nbytes=1e12)
        per_second = round(1.0 / config.control_period)
        n_steps = round(sim_seconds / config.control_period)
        seen = links = 0
        last_cell = [None] * len(rovers)
        t0 = time.process_time()
        for k in range(n_steps):
            world.step()
            for i, r in enumerate(rovers):
                if poll and r.cell != last_cell[i]:
                    last_cell[i] = r.cell
                    seen += len(world.cells_in_view(r, 3, line_of_sight=True))
            if k % per_second == 0:
                for r in rovers:
                    if r.status != DRIVING:
                        r.follow(loop(world, r))
                if pairs and poll:
                    links += int(world.links(pairs, LONG_RANGE).sum())
                    links += int(world.links(pairs, SHORT_RANGE).sum())
        cpu = time.process_time() - t0
        info = {
            "physics_share": world.physics_cpu / cpu,
            "statuses": sorted({r.status for r in rovers}),
            "tilt_max_deg": round(max(math.degrees(r.pose.tilt) for r in rovers), 1),
            "cells_seen": seen,
            "links_up": links,
            "mill_samples": sum(len(r.mill.readings) for r in rovers if r.mill),
        }
        return cpu, info


def rover_table(args, config, terrain, hf, label) -> list[dict]:
    rows = []
    for n in args.rovers:
        raw = [measure_raw(terrain, n, config, hf, args.seconds) for _ in range(args.repeats)]
        full_runs = [
            measure_full(terrain, n, config, hf, args.seconds) for _ in range(args.repeats)
        ]
        full = [f[0] for f in full_runs]
        r_raw, r_full = statistics.median(raw), statistics.median(full)
        row = {
            "map": label,
            "rovers": n,
            "raw_steps_per_s": round(args.seconds / config.physics_dt / r_raw),
            "raw_rt": round(args.seconds / r_raw, 1),
            "full_rt": round(args.seconds / r_full, 1),
            "overhead_vs_raw_pct": round(100 * (r_full - r_raw) / r_raw, 1),
            # CPU beyond stepSimulation within the same full run, over stepSimulation's share
            "overhead_pct": round(
                100
                * statistics.median(
                    (1 - f[1]["physics_share"]) / f[1]["physics_share"] for f in full_runs
                ),
                1,
            ),
            "cpu_per_rover_step_us": round(
                1e6 * r_full / (args.seconds / config.physics_dt) / n, 1
            ),
            **full_runs[0][1],
        }
        rows.append(row)
        log(
            f"{label:>14} n={n:2d}: raw {row['raw_rt']:6.1f}x  full {row['full_rt']:6.1f}x  "
            f"overhead {row['overhead_pct']:5.1f} % "
            f"(vs raw scene {row['overhead_vs_raw_pct']:5.1f} %)"
            f"  {row['statuses']}"
        )
    return rows


def breakdown_table(args, terrain) -> list[dict]:
    """Where the overhead beyond stepSimulation goes, 5 rovers, feature by feature."""
    variants = [
        ("control + watchdogs", {"mill_rate": 0.0, "odometry": False, "poll": False}),
        ("+ odometry noise", {"mill_rate": 0.0, "odometry": True, "poll": False}),
        ("+ 10 Hz mills", {"mill_rate": 10.0, "odometry": True, "poll": False}),
        ("+ 20 Hz mills", {"mill_rate": 20.0, "odometry": True, "poll": False}),
        ("+ sensing, radio polls, exchange (full)", FULL),
    ]
    config = PhysicsConfig()
    results: dict[str, list[float]] = {name: [] for name, _ in variants}
    rts: dict[str, list[float]] = {name: [] for name, _ in variants}
    for _ in range(args.repeats):  # interleaved, so machine load hits all variants alike
        for name, feats in variants:
            cpu, info = measure_full(terrain, 5, config, None, args.seconds, features=feats)
            share = info["physics_share"]
            results[name].append(100 * (1 - share) / share)
            rts[name].append(args.seconds / cpu)
    rows = []
    for name, _ in variants:
        row = {
            "variant": name,
            "overhead_pct": round(statistics.median(results[name]), 1),
            "full_rt": round(statistics.median(rts[name]), 1),
        }
        rows.append(row)
        log(f"{name:>40}: overhead {row['overhead_pct']:5.1f} %, {row['full_rt']:5.1f}x")
    return rows


def settings_table(args, terrain) -> list[dict]:
    rows = []
    for dt, iters in [
        (1 / 240, 10),
        (1 / 120, 10),
        (1 / 60, 10),
        (1 / 60, 20),
        (1 / 60, 50),
        (1 / 30, 10),
    ]:
        steps = max(1, round(0.1 / dt))
        cfg = PhysicsConfig(physics_dt=dt, solver_iterations=iters, control_period=steps * dt)
        full = statistics.median(
            measure_full(terrain, 5, cfg, None, args.seconds)[0] for _ in range(args.repeats)
        )
        straight = round(straight_drive(cfg), 2)
        rows.append(
            {
                "dt": round(dt, 5),
                "iterations": iters,
                "full_rt_5": round(args.seconds / full, 1),
                "straight_err_pct": straight,
            }
        )
        log(
            f"dt=1/{round(1 / dt)} it={iters}: 5 rovers {args.seconds / full:6.1f}x, "
            f"straight-drive error {straight} %"
        )
    return rows


def hazard_table(config: PhysicsConfig | None = None, hf=None, band=12, quiet=False) -> list:
    """Traversability per hazard level: 16 lanes (2 seeds x 8) crossing ``band`` cells."""
    rows = []
    for level in (1, 2, 3, 4, 5):
        runs = [
            hazard_trials(level, lanes=8, band=band, seed=s, config=config, heightfield=hf)
            for s in (0, 1)
        ]
        ok = sum(r["success_rate"] * r["trials"] for r in runs) / sum(r["trials"] for r in runs)
        speeds = [r["mean_speed"] for r in runs if r["mean_speed"] > 0]
        row = {
            "level": level,
            "trials": sum(r["trials"] for r in runs),
            "success_rate": round(ok, 3),
            "mean_speed": round(statistics.mean(speeds), 4) if speeds else 0.0,
            "peak_tilt_deg": round(statistics.mean(r["mean_peak_tilt_deg"] for r in runs), 1),
        }
        rows.append(row)
        if not quiet:
            log(
                f"hazard {level}: success {100 * ok:5.1f} % of {row['trials']}, "
                f"speed {row['mean_speed']} m/s, peak tilt {row['peak_tilt_deg']} deg"
            )
    return rows


NO_EXTRAS = {"mill_rate": 0.0, "odometry": False, "poll": False}


def exploration_rt(config: PhysicsConfig, hf, seconds: float, n: int = 3) -> float:
    """Sim / CPU seconds of ``n`` rovers looping on the 2 m-cell exploration map (no field,
    no polling: what an exploration run steps)."""
    return seconds / measure_full(load_map("rugged"), n, config, hf, seconds, features=NO_EXTRAS)[0]


def knob_variants() -> list[tuple[str, PhysicsConfig, HeightfieldConfig | None]]:
    ex = HeightfieldConfig.exploration()
    d = PhysicsConfig()
    old = dict(
        physics_dt=1 / 60,
        solver_iterations=10,
        implicit_cylinders=False,
        renderer=True,
        sleep_parked=False,
        contact_erp=None,
    )
    base = PhysicsConfig(**old)
    return [
        ("old defaults: dt 1/60, 10 it, hull wheels, 0.5 m", base, ex),
        ("renderer off", PhysicsConfig(**{**old, "renderer": False}), ex),
        ("implicit cylinders", PhysicsConfig(**{**old, "implicit_cylinders": True}), ex),
        ("5 solver iterations", PhysicsConfig(**{**old, "solver_iterations": 5}), ex),
        ("dt 1/40", PhysicsConfig(**{**old, "physics_dt": 1 / 40}), ex),
        ("dt 1/30", PhysicsConfig(**{**old, "physics_dt": 1 / 30}), ex),
        (
            "dt 1/30, implicit cylinders",
            PhysicsConfig(**{**old, "physics_dt": 1 / 30, "implicit_cylinders": True}),
            ex,
        ),
        (
            "dt 1/30, 5 iterations",
            PhysicsConfig(**{**old, "physics_dt": 1 / 30, "solver_iterations": 5}),
            ex,
        ),
        ("control period 0.2 s", PhysicsConfig(**{**old, "control_period": 0.2}), ex),
        ("sleep parked rovers", PhysicsConfig(**{**old, "sleep_parked": True}), ex),
        ("vertex spacing 0.67 m", base, HeightfieldConfig(cell_size=2.0, vertex_spacing=2 / 3)),
        ("new defaults", d, ex),
        ("new defaults, implicit cylinders", PhysicsConfig(implicit_cylinders=True), ex),
    ]


def knobs_table(args) -> list[dict]:
    """Speed (3 rovers, exploration map) and accuracy (straight drive, hazard table at the
    exploration scale: 2 m cells, a 6-cell = 12 m band) per knob."""
    variants = knob_variants()
    if args.only:
        variants = [v for v in variants if any(o in v[0] for o in args.only)]
    rts: dict[str, list[float]] = {name: [] for name, _, _ in variants}
    for _ in range(args.repeats):  # interleaved, so machine load hits all variants alike
        for name, cfg, hf in variants:
            rts[name].append(exploration_rt(cfg, hf, args.seconds))
    rows = []
    for name, cfg, hf in variants:
        table = hazard_table(cfg, hf or HeightfieldConfig.exploration(), band=6, quiet=True)
        row = {
            "knob": name,
            "rt_3_rovers": round(statistics.median(rts[name]), 1),
            "straight_err_pct": round(straight_drive(cfg), 2),
            "hazard": [(r["success_rate"], r["mean_speed"], r["peak_tilt_deg"]) for r in table],
        }
        rows.append(row)
        hz = "  ".join(
            f"L{i + 1} {s:.2f}/{v:.3f}/{t:4.1f}" for i, (s, v, t) in enumerate(row["hazard"])
        )
        log(
            f"{name:>48}: {row['rt_3_rovers']:6.1f}x  "
            f"straight {row['straight_err_pct']:+.2f} %  {hz}"
        )
    return rows


# --- accuracy guards: what the studies need (docs/physics.md, "Accuracy guards") -------------
# Each against the reference physics (dt 1/60, hull wheels, 50 solver iterations, full
# fidelity) on the same scenes. Fixed before any lever was measured against them.
GUARD_SUCCESS_LANES = 1  # hazard trials: successes within one lane of 16, at every level
GUARD_SPEED = 0.02  # mean crossing speed within 2 % of the reference's, at every level
GUARD_TILT_DEG = 2.0  # mean peak tilt within 2 degrees, at every level
GUARD_STRAIGHT = 0.02  # straight drive within 2 % of v*T
GUARD_TURN_DEG = 2.0  # a 90-degree turn on the spot within 2 degrees of the commanded heading
GUARD_DRIFT_M, GUARD_DRIFT_DEG = 0.01, 0.5  # a parked rover over 60 s


def guard_variants() -> list[tuple[str, PhysicsConfig]]:
    def cfg(**kw) -> PhysicsConfig:
        return PhysicsConfig(**kw)

    levers = {"fidelity": "adaptive", "kinematic_level": 3}
    adaptive = {**levers, **LEVERS_OFF}
    return [
        ("reference: dt 1/60, 50 it, full", cfg(physics_dt=1 / 60, solver_iterations=50)),
        ("old defaults: dt 1/40, 10 it, full", cfg(fidelity="full", solver_iterations=10)),
        ("dt 1/40, 50 it, full", cfg(fidelity="full", solver_iterations=50)),
        (
            "dt 1/40, 10 it, adaptive L1",
            cfg(solver_iterations=10, **{**adaptive, "kinematic_level": 1}),
        ),
        ("dt 1/40, 10 it, adaptive L3", cfg(solver_iterations=10, **adaptive)),
        ("dt 1/40, 50 it, adaptive L3", cfg(solver_iterations=50, **adaptive)),
        (
            "dt 1/30, 50 it, adaptive L3",
            cfg(physics_dt=1 / 30, control_period=0.1, solver_iterations=50, **adaptive),
        ),
        # the levers of the cost account (physics_cost.py): the rows above have them off
        ("dt 1/40, 50 it, adaptive L3 + levers", cfg(solver_iterations=50, **levers)),
        ("dt 1/40, 20 it, adaptive L3 + levers", cfg(solver_iterations=20, **levers)),
        ("dt 1/40, 10 it, adaptive L3 + levers", cfg(solver_iterations=10, **levers)),
        (
            "dt 1/30, 20 it, adaptive L3 + levers",
            cfg(physics_dt=1 / 30, control_period=0.1, solver_iterations=20, **levers),
        ),
    ]


def exploration_slice_rt(cfg: PhysicsConfig, steps: int = 150) -> float:
    """Sim / CPU seconds of the first ``steps`` brain ticks of the 48 x 48 rendezvous run (3
    rovers, seed 0): the issue's speed scene, cut short so every lever can be timed."""
    import marsbullet.missions.exploration as mission

    t0 = time.process_time()
    record = mission.run(
        mission.Params(
            map="random",
            size=(48, 48),
            robots=3,
            strategy="rendezvous",
            connection_time=100,
            body="physics",
            fidelity=cfg.fidelity,
            max_steps=steps,
        ),
        0,
        physics=cfg,
    )
    return record["sim_time"] / (time.process_time() - t0)


def guard_row(name: str, cfg: PhysicsConfig, ref: dict | None) -> dict:
    """Every guard for one variant; ``ref`` is the reference row (None: this is it)."""
    ex = HeightfieldConfig.exploration()
    terrain = load_map("rugged")
    hz = hazard_table(cfg, ex, band=6, quiet=True)
    drift_m, drift_deg = parked_drift(terrain, sloped_park_cell(terrain, ex), cfg, ex)
    row = {
        "variant": name,
        "hazard": [
            (round(r["success_rate"] * r["trials"]), r["mean_speed"], r["peak_tilt_deg"])
            for r in hz
        ],
        "straight_err_pct": round(straight_drive(cfg), 2),
        "turn_err_deg": round(turn_on_the_spot(cfg), 2),
        "park_drift_mm": round(1000 * drift_m, 2),
        "park_drift_deg": round(drift_deg, 3),
    }
    fails = []
    if ref is not None:
        for level, (mine, theirs) in enumerate(zip(row["hazard"], ref["hazard"], strict=True), 1):
            if abs(mine[0] - theirs[0]) > GUARD_SUCCESS_LANES:
                fails.append(f"L{level} success {mine[0]} vs {theirs[0]}")
            if theirs[1] > 0 and abs(mine[1] - theirs[1]) > GUARD_SPEED * theirs[1]:
                fails.append(f"L{level} speed {mine[1]} vs {theirs[1]}")
            if abs(mine[2] - theirs[2]) > GUARD_TILT_DEG:
                fails.append(f"L{level} tilt {mine[2]} vs {theirs[2]}")
    if abs(row["straight_err_pct"]) > 100 * GUARD_STRAIGHT:
        fails.append(f"straight {row['straight_err_pct']} %")
    if abs(row["turn_err_deg"]) > GUARD_TURN_DEG:
        fails.append(f"turn {row['turn_err_deg']} deg")
    if drift_m > GUARD_DRIFT_M or drift_deg > GUARD_DRIFT_DEG:
        fails.append(f"park {row['park_drift_mm']} mm / {row['park_drift_deg']} deg")
    row["fails"] = fails
    row["passes"] = not fails
    return row


def guards_table(args) -> list[dict]:
    """Speed (3 rovers looping on the exploration map, sim / CPU, interleaved medians) and the
    accuracy guards per lever."""
    variants = guard_variants()
    if args.only:
        variants = [
            v for v in variants if v[0].startswith("reference") or any(o in v[0] for o in args.only)
        ]
    rts: dict[str, list[float]] = {name: [] for name, _ in variants}
    for _ in range(args.repeats):  # interleaved, so machine load hits all variants alike
        for name, cfg in variants:
            rts[name].append(exploration_slice_rt(cfg))
    rows, ref = [], None
    for name, cfg in variants:
        row = guard_row(name, cfg, ref)
        if ref is None:
            ref = row
        row["rt_48x48_slice"] = round(statistics.median(rts[name]), 1)
        rows.append(row)
        hz = "  ".join(
            f"L{i + 1} {n}/{v:.3f}/{t:4.1f}" for i, (n, v, t) in enumerate(row["hazard"])
        )
        verdict = "PASS" if row["passes"] else "FAIL: " + "; ".join(row["fails"])
        log(
            f"{name:>44}: {row['rt_48x48_slice']:6.1f}x  "
            f"straight {row['straight_err_pct']:+.2f} %  "
            f"turn {row['turn_err_deg']:+.2f} deg  park {row['park_drift_mm']} mm/"
            f"{row['park_drift_deg']} deg  {hz}  {verdict}"
        )
    return rows


GUARDS_WHO = "bench_physics.py --guards-docs"  # its blocks' markers in docs/physics.md


def guards_markdown(rows: list[dict], chosen: str) -> str:
    """The knob table of docs/physics.md from a --guards --json output."""
    head = (
        "| lever | 48x48 slice, sim / CPU | L1-L5: successes of 16 / speed [m/s] / peak tilt [deg] "
        "| straight | turn 90 deg | parked 60 s | guards |\n|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        hz = "<br>".join(f"L{i + 1} {n}/{v:.3f}/{t:.1f}" for i, (n, v, t) in enumerate(r["hazard"]))
        name = f"**{r['variant']}** (chosen)" if r["variant"] == chosen else r["variant"]
        verdict = (
            "reference"
            if r["variant"].startswith("reference")
            else ("pass" if r["passes"] else "fail: " + "; ".join(r["fails"]))
        )
        lines.append(
            f"| {name} | {r['rt_48x48_slice']} | {hz} | {r['straight_err_pct']:+.2f} % "
            f"| {r['turn_err_deg']:+.2f} deg | {r['park_drift_mm']} mm, {r['park_drift_deg']} deg "
            f"| {verdict} |"
        )
    return head + "\n".join(lines) + "\n"


def write_guards_docs(json_path: str, chosen: str, block: str = "") -> None:
    """Replace a generated knob table in docs/physics.md with the one from ``json_path``
    (``block``: the name of a second table, e.g. a re-check after a rover change)."""
    from pathlib import Path

    from marsbullet.core.docblocks import write_block

    rows = json.loads(Path(json_path).read_text())["guards"]
    docs = Path(__file__).resolve().parents[1] / "docs" / "physics.md"
    who = f"{GUARDS_WHO} {block}" if block else GUARDS_WHO
    write_block(docs, who, guards_markdown(rows, chosen))


def quick_study_guard(out_dir: str, reference: str | None = None) -> dict:
    """The --quick validation design's guard: every paired physics moves-per-cell and
    finish-time (steps) mean, per (strategy, robots), within the 95 % t-interval of the
    committed reference's seeds; verdicts listed side by side."""
    import csv
    from pathlib import Path

    from scipy import stats

    ref_dir = (
        Path(reference)
        if reference
        else (Path(__file__).resolve().parents[1] / "experiments/validation/reference_quick")
    )

    def groups(path: Path) -> dict:
        out: dict = {}
        with open(path) as fh:
            for r in csv.DictReader(fh):
                key = (r["strategy"], int(r["robots"]))
                out.setdefault(key, []).append(r)
        return out

    def verdicts(path: Path) -> dict:
        with open(path) as fh:
            return {r["finding"]: r["verdict"] for r in csv.DictReader(fh)}

    ref = groups(ref_dir / "exploration_pairs.csv")
    new = groups(Path(out_dir) / "exploration_pairs.csv")
    rows, ok = [], True
    for key in sorted(ref):
        for metric in ("physics_moves_per_cell", "physics_steps"):
            a = [float(r[metric]) for r in ref[key]]
            b = [float(r[metric]) for r in new.get(key, [])]
            n = len(a)
            half = stats.t.ppf(0.975, n - 1) * statistics.stdev(a) / math.sqrt(n)
            mean_a, mean_b = statistics.mean(a), statistics.mean(b) if b else math.nan
            inside = bool(abs(mean_b - mean_a) <= half)
            ok = ok and inside
            rows.append(
                {
                    "strategy": key[0],
                    "robots": key[1],
                    "metric": metric,
                    "reference_mean": round(mean_a, 4),
                    "ci_half_width": round(half, 4),
                    "new_mean": round(mean_b, 4),
                    "inside": inside,
                }
            )
            log(
                f"{key[0]:>10} x{key[1]} {metric:>22}: ref {mean_a:.4f} +- {half:.4f}, "
                f"new {mean_b:.4f} {'ok' if inside else 'OUTSIDE'}"
            )
    v_ref = verdicts(ref_dir / "verdicts.csv")
    v_new = verdicts(Path(out_dir) / "verdicts.csv")
    changed = {f: (v_ref[f], v_new.get(f)) for f in v_ref if v_ref[f] != v_new.get(f)}
    log(f"quick-study guard: {'PASS' if ok else 'FAIL'}; verdicts changed: {changed or 'none'}")
    return {"rows": rows, "passes": ok, "verdicts_changed": changed}


def _current_rss_mb() -> float:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
    return float("nan")


def leak_check(config: PhysicsConfig, worlds: int = 40) -> dict:
    """Build, run and close ``worlds`` 5-rover worlds in one process; current RSS must not
    trend upwards (it oscillates with the allocator, it does not grow per world)."""
    terrain = load_map("rugged")
    samples = {}
    for k in range(1, worlds + 1):
        world, _ = build(terrain, 5, config, None, 0)
        world.run(1.0)
        world.close()
        if k in (1, 10, 20, 30, worlds):
            samples[k] = round(_current_rss_mb(), 1)
    return {"worlds": worlds, "current_rss_mb_after": samples}


def _scene(name: str):
    if name == "rugged100":
        return load_map("rugged"), None
    if name == "rugged200":
        return generate_rugged(Streams(8), 200, 200), None
    if name == "explore2m":
        return load_map("rugged"), HeightfieldConfig.exploration()
    raise SystemExit(f"unknown scene {name}")


def memory_child(scene: str, n: int, renderer: bool) -> None:
    """Run one scene for 10 s in this (fresh) process and print its peak RSS in MB."""
    terrain, hf = _scene(scene)
    config = PhysicsConfig(renderer=renderer)
    measure_full(terrain, n, config, hf, 10.0)
    print(round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1))


def memory_table() -> list[dict]:
    import subprocess

    rows = []
    for scene, n in (("rugged100", 10), ("rugged200", 5), ("explore2m", 5)):
        for renderer in (True, False):
            cmd = [sys.executable, __file__, "--memory-child", scene, str(n), str(int(renderer))]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            rows.append(
                {
                    "scene": scene,
                    "rovers": n,
                    "renderer": renderer,
                    "peak_rss_mb": float(out.split()[-1]),
                }
            )
            log(f"memory {scene} n={n} renderer={renderer}: {rows[-1]['peak_rss_mb']} MB")
    return rows


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rovers", type=int, nargs="+", default=[1, 2, 5, 10])
    p.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per run")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--hazard-table", action="store_true")
    p.add_argument("--settings", action="store_true")
    p.add_argument("--no-maps", action="store_true", help="skip the map-size table")
    p.add_argument("--json", action="store_true")
    p.add_argument("--breakdown", action="store_true", help="overhead per feature, 5 rovers")
    p.add_argument("--memory", action="store_true", help="peak RSS per scene (fresh processes)")
    p.add_argument("--memory-child", nargs=3, help=argparse.SUPPRESS)
    p.add_argument("--knobs", action="store_true", help="speed and accuracy per physics knob")
    p.add_argument("--only", nargs="+", help="--knobs: only variants whose name contains these")
    p.add_argument("--guards", action="store_true", help="accuracy guards and speed per lever")
    p.add_argument(
        "--quick-study",
        nargs="+",
        metavar="DIR",
        help="a reproduce validation --quick output [and the reference to hold it to]",
    )
    p.add_argument(
        "--guards-docs",
        nargs="+",
        metavar="JSON CHOSEN [BLOCK]",
        help="write the knob table of docs/physics.md from a --guards --json output (BLOCK: "
        "a second generated table of that name)",
    )
    p.add_argument(
        "--cost",
        nargs="+",
        metavar="RUN",
        help="cost account of named whole runs (physics_cost.py: explore48, base1 ... "
        "rendezvous5, anomaly5, or all)",
    )
    p.add_argument(
        "--variants",
        nargs="+",
        default=["after"],
        help="--cost: physics variants, run side by side (after, before, full)",
    )
    p.add_argument("--cost-docs", metavar="JSON", help="write docs/physics.md's cost table")
    p.add_argument("--states", action="store_true", help="CPU per rover-period per state")
    p.add_argument("--states-docs", metavar="JSON", help="write docs/physics.md's state table")
    p.add_argument(
        "--targets-docs",
        nargs=3,
        metavar=("COST_JSON", "STATES_JSON", "DESIGN_CSV"),
        help="write docs/physics.md's targets table from the committed cost outputs",
    )
    args = p.parse_args(argv)
    # the whole-run cost account lives beside this script (imported here: the docs test loads
    # this file by path, without its folder on sys.path)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from physics_cost import (
        cost_main,
        states_table,
        write_cost_docs,
        write_states_docs,
        write_targets_docs,
    )

    if args.targets_docs:
        write_targets_docs(*args.targets_docs)
        return
    if args.states_docs:
        write_states_docs(args.states_docs)
        return
    if args.cost_docs:
        write_cost_docs(args.cost_docs)
        return
    if args.guards_docs:
        write_guards_docs(*args.guards_docs)
        return
    if args.memory_child:
        scene, n, renderer = args.memory_child
        memory_child(scene, int(n), bool(int(renderer)))
        return
    config = PhysicsConfig()
    out: dict = {
        "config": {
            "physics_dt": config.physics_dt,
            "solver_iterations": config.solver_iterations,
            "control_period": config.control_period,
        }
    }
    if args.hazard_table:
        out["hazard_table"] = hazard_table(config)
    elif args.knobs:
        out["knobs"] = knobs_table(args)
    elif args.guards:
        out["guards"] = guards_table(args)
    elif args.cost:
        out["cost"] = cost_main(args)
    elif args.states:
        out["states"] = states_table(args.repeats, log)
    elif args.quick_study:
        out["quick_study"] = quick_study_guard(*args.quick_study[:2])
    elif args.breakdown:
        out["breakdown"] = breakdown_table(args, load_map("rugged"))
    elif args.memory:
        out["memory"] = memory_table()
        out["leak_check"] = leak_check(config)
        log(f"leak check: {out['leak_check']}")
    elif args.settings:
        out["settings"] = settings_table(args, load_map("rugged"))
    else:
        out["rovers"] = rover_table(args, config, load_map("rugged"), None, "rugged 100x100")
        if not args.no_maps:
            maps = []
            for size in (50, 200):
                t = generate_rugged(Streams(8), size, size)
                maps += rover_table(
                    argparse.Namespace(**{**vars(args), "rovers": [5]}),
                    config,
                    t,
                    None,
                    f"rugged {size}x{size}",
                )
            t = load_map("rugged")
            maps += rover_table(
                argparse.Namespace(**{**vars(args), "rovers": [5]}),
                config,
                t,
                HeightfieldConfig.exploration(),
                "explore 2 m cells",
            )
            out["maps"] = maps
        out["peak_rss_mb_this_process"] = round(
            resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1
        )
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")


if __name__ == "__main__":
    main()
