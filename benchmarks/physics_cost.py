"""The cost account of whole physics runs (``bench_physics.py --cost``): what a run's control
periods were simulated as and where its CPU went, per named configuration and physics variant.

    python benchmarks/bench_physics.py --cost explore48                 # one named run, printed
    python benchmarks/bench_physics.py --cost all --variants before after --json > COST.json
    python benchmarks/bench_physics.py --cost-docs COST.json            # docs/physics.md table

Named runs: ``explore48`` (48 x 48 random map, 3 rovers, rendezvous, connectionTime 100, seed
0: the speed scene), ``base1`` / ``base3`` / ``base5`` / ``rendezvous1`` / ``rendezvous3`` /
``rendezvous5`` (the validation design's exploration runs: the rugged 100 x 100 map,
connectionTime 400, seed 0) and ``anomaly5`` (the rugged map, 5 rovers, 100 steps, seed 0).
Variants: ``after`` (the defaults), ``after+moves`` (the defaults with kinematic manoeuvres on),
``before`` (adaptive fidelity with its four levers off: the physics of before they existed, byte
for byte) and ``full`` (fidelity full).

The CPU of a run is ``time.process_time`` around it; the parts inside are wall-clock
``perf_counter`` seconds kept by the world (bodies/physics/cost.py), which agree with CPU when
the run has a core to itself, and ``brain and rest`` is the CPU the parts do not account for
(the mission brain, the episode loop, the record).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from marsbullet.bodies.physics import PhysicsConfig
from marsbullet.bodies.physics.config import LEVERS_OFF
from marsbullet.bodies.physics.cost import STATES

COST_WHO = "bench_physics.py --cost-docs"  # its block's markers in docs/physics.md

RUNS = {
    "explore48": ("explore", {"map": "random", "size": (48, 48), "robots": 3,
                              "strategy": "rendezvous", "connection_time": 100}),
    **{
        f"{strategy}{n}": ("explore", {"map": "rugged", "robots": n, "strategy": strategy,
                                      "connection_time": 400})
        for strategy in ("base", "rendezvous")
        for n in (1, 3, 5)
    },
    "anomaly5": ("anomaly", {"map": "rugged", "robots": 5, "steps": 100,
                             "record_tracks": False}),
}  # fmt: skip
PARTS = ("physics", "rovers", "supervisor", "sensing", "links", "mills", "transfers")


def variant(name: str) -> tuple[str, PhysicsConfig]:
    """(fidelity, physics settings) of a variant name."""
    if name == "after":
        return "adaptive", PhysicsConfig(fidelity="adaptive")
    if name == "after+moves":  # the defaults with kinematic manoeuvres on
        return "adaptive", PhysicsConfig(fidelity="adaptive", kinematic_manoeuvres=True)
    if name == "before":
        return "adaptive", PhysicsConfig(fidelity="adaptive", **LEVERS_OFF)
    if name == "full":
        return "full", PhysicsConfig(fidelity="full")
    raise SystemExit(f"--variants: unknown variant {name!r} (after, after+moves, before, full)")


def cost_run(run: str, variant_name: str, seed: int = 0) -> dict:
    """One named run under one variant: its cost account, CPU and outcome."""
    import marsbullet.missions.anomaly as anomaly
    import marsbullet.missions.exploration as exploration

    if run not in RUNS:
        raise SystemExit(f"--cost: unknown run {run!r} ({', '.join(RUNS)}, all)")
    command, params = RUNS[run]
    fidelity, cfg = variant(variant_name)
    module = exploration if command == "explore" else anomaly
    p = module.Params(**params, body="physics", fidelity=fidelity)
    t0 = time.process_time()
    record = module.run(p, seed, physics=cfg)
    cpu = time.process_time() - t0
    timing = record["timing"]
    acct = timing["cost"]
    parts = {k: acct["seconds"].get(k, 0.0) for k in PARTS}
    parts["brain and rest"] = max(0.0, cpu - sum(parts.values()))
    return {
        "run": run,
        "variant": variant_name,
        "seed": seed,
        "cpu_s": round(cpu, 2),
        "sim_s": record["sim_time"],
        "sim_over_cpu": round(record["sim_time"] / cpu, 1),
        "peak_rss_mb": timing.get("peak_rss_mb"),
        "completed": record.get("completed"),
        "lost": len(record.get("lost_rovers", [])),
        "periods": acct["periods"],
        "physics_periods": acct["physics_periods"],
        "rover_periods": acct["rover_periods"],
        "parts_s": {k: round(v, 2) for k, v in parts.items()},
    }


def cost_table(runs: list[str], variants: list[str], log) -> list[dict]:
    names = list(RUNS) if runs == ["all"] else runs
    rows = []
    for run in names:
        for v in variants:  # side by side: the variants of a run one after the other
            row = cost_run(run, v)
            log(describe(row))
            rows.append(row)
    return rows


def describe(row: dict) -> str:
    rp = row["rover_periods"]
    total = sum(rp.values()) or 1
    states = ", ".join(f"{s} {100 * n / total:.1f} %" for s, n in rp.items() if n)
    parts = ", ".join(f"{k} {v:.1f} s" for k, v in row["parts_s"].items() if v >= 0.05)
    return (
        f"{row['run']} [{row['variant']}]: {row['cpu_s']} s CPU for {row['sim_s']:.0f} s "
        f"simulated ({row['sim_over_cpu']}x); periods {row['periods']}, with stepSimulation "
        f"{row['physics_periods']}; rover-periods: {states}; parts: {parts}"
    )


def cost_markdown(rows: list[dict]) -> str:
    """The cost-account table of docs/physics.md from a --cost --json output."""
    full = [s for s in STATES if s.startswith("full:")]
    head = (
        "| run | physics | CPU [s] | sim / CPU | periods stepped | rover-periods: full "
        "(largest causes) | kinematic | parked | frozen | CPU: physics / rovers / supervisor "
        "+ sensing + links / brain and rest [s] |\n|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    paired = {r["run"] for r in rows if r["variant"] == "before"}
    for r in rows:
        if r["run"] not in paired:  # after-only rows feed the design estimate
            continue
        rp = r["rover_periods"]
        total = sum(rp.values()) or 1

        def pct(n: int, total: int = total) -> str:
            return f"{100 * n / total:.1f} %"

        nfull = sum(rp[s] for s in full)
        causes = sorted(((rp[s], s[5:]) for s in full if rp[s]), reverse=True)[:3]
        why = ", ".join(f"{c} {pct(n)}" for n, c in causes)
        ps = r["parts_s"]
        sup = ps["supervisor"] + ps["sensing"] + ps["links"]
        lines.append(
            f"| {r['run']} | {r['variant']} | {r['cpu_s']:.1f} | {r['sim_over_cpu']:.0f}x "
            f"| {100 * r['physics_periods'] / max(r['periods'], 1):.0f} % "
            f"| {pct(nfull)} ({why}) | {pct(rp['kinematic'])} | {pct(rp['parked'])} "
            f"| {pct(rp['frozen'])} | {ps['physics']:.1f} / {ps['rovers']:.1f} / {sup:.1f} "
            f"/ {ps['brain and rest']:.1f} |"
        )
    return head + "\n".join(lines) + "\n"


def write_cost_docs(json_path: str) -> None:
    from marsbullet.core.docblocks import write_block

    rows = json.loads(Path(json_path).read_text())["cost"]
    docs = Path(__file__).resolve().parents[1] / "docs" / "physics.md"
    write_block(docs, COST_WHO, cost_markdown(rows))


# ---------------------------------------------------------------------- per-state unit costs
STATES_WHO = "bench_physics.py --states-docs"


def _state_scene(cfg: PhysicsConfig, state: str, n: int = 3, seconds: float = 20.0) -> float:
    """CPU microseconds per rover per control period (world.step, all Python included) of
    ``n`` rovers all in one state on a flat 60 x 60 map at 2 m cells."""
    from marsbullet.bodies.physics import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig
    from marsbullet.terrain.maps import generate_flat

    with PhysicsWorld(generate_flat(60, 60), cfg, seed=0,
                      heightfield=HeightfieldConfig.exploration()) as w:  # fmt: skip
        rovers = [w.add_rover((3, 5 + 6 * k)) for k in range(n)]
        w.settle(3.0)  # parked: at rest, braked (asleep, or frozen with the levers)
        if state != "parked":
            for r in rovers:
                r.follow([(110.0, r.pose.y)])  # far ahead: cruising the whole window
        w.run(3.0)
        want = {"parked": ("parked", "frozen"), "driving": ("kinematic", "full:fidelity")}
        if not all(r.mode in want[state] for r in rovers):
            raise RuntimeError(f"{state}: rovers are {[r.mode for r in rovers]}")
        t0 = time.process_time()
        w.run(seconds)
        cpu = time.process_time() - t0
    return 1e6 * cpu / (seconds / cfg.control_period) / n


def states_table(repeats: int, log) -> list[dict]:
    """Per rover state and variant: CPU microseconds per rover per control period, median of
    ``repeats`` runs (variants interleaved, so load hits them alike)."""
    cases = [
        ("driving, full physics", "driving", "full"),
        ("driving kinematically", "driving", "before"),
        ("driving kinematically", "driving", "after"),
        ("parked", "parked", "full"),
        ("parked", "parked", "before"),
        ("parked", "parked", "after"),
    ]
    times: dict[int, list[float]] = {i: [] for i in range(len(cases))}
    for _ in range(repeats):
        for i, (_, state, v) in enumerate(cases):
            times[i].append(_state_scene(variant(v)[1], state))
    rows = []
    for i, (label, _, v) in enumerate(cases):
        vals = sorted(times[i])
        rows.append({"state": label, "variant": v, "us_per_rover_period": round(
            vals[len(vals) // 2], 1), "runs_us": [round(x, 1) for x in times[i]]})  # fmt: skip
        log(f"{label:24s} [{v}]: {rows[-1]['us_per_rover_period']} us per rover-period")
    return rows


def states_markdown(rows: list[dict]) -> str:
    head = (
        "| rover state | physics | CPU per rover per control period [µs] | runs [µs] |\n"
        "|---|---|---|---|\n"
    )
    return (
        head
        + "\n".join(
            f"| {r['state']} | {r['variant']} | {r['us_per_rover_period']} "
            f"| {', '.join(str(x) for x in r['runs_us'])} |"
            for r in rows
        )
        + "\n"
    )


def write_states_docs(json_path: str) -> None:
    from marsbullet.core.docblocks import write_block

    rows = json.loads(Path(json_path).read_text())["states"]
    docs = Path(__file__).resolve().parents[1] / "docs" / "physics.md"
    write_block(docs, STATES_WHO, states_markdown(rows))


def cost_main(args) -> list[dict]:
    def log(msg: str) -> None:
        sys.stderr.write(msg + "\n")
        sys.stderr.flush()

    return cost_table(args.cost, args.variants, log)


# ---------------------------------------------------------------------- the targets
TARGETS_WHO = "bench_physics.py --targets-docs"


def targets_markdown(cost: list[dict], states: list[dict], design_line: str) -> str:
    """The targets of the physics-cost levers, from the committed cost, state and design
    outputs: before (levers off), after (the defaults), the target, met or by how much not."""
    runs = {(r["run"], r["variant"]): r for r in cost}
    unit = {(r["state"], r["variant"]): r["us_per_rover_period"] for r in states}

    used: set[str] = set()

    def run_fig(run: str, key: str) -> tuple[float | None, float | None]:
        b = runs.get((run, "before"))
        a = runs.get((run, "after")) or runs.get((run, "after+moves"))
        if a:
            used.add(a["variant"])
        return (b[key] if b else None, a[key] if a else None)

    rows = [
        ("48 x 48, 3 rovers, rendezvous, ct 100: sim / CPU", *run_fig("explore48", "sim_over_cpu"),
         ">=", 500.0, "x"),
        ("rugged 100 x 100, rendezvous, 3 rovers, ct 400: CPU", *run_fig("rendezvous3", "cpu_s"),
         "<=", 40.0, " s"),
        ("rugged 100 x 100, base, 1 rover, ct 400: CPU", *run_fig("base1", "cpu_s"),
         "<=", 60.0, " s"),
        ("anomaly, rugged, 5 rovers, 100 steps: CPU", *run_fig("anomaly5", "cpu_s"),
         "<=", 8.0, " s"),
        ("parked rover, per control period", unit.get(("parked", "before")),
         unit.get(("parked", "after")), "<=", 5.0, " µs"),
        ("kinematic driving rover, per control period",
         unit.get(("driving kinematically", "before")),
         unit.get(("driving kinematically", "after")), "<=", 10.0, " µs"),
    ]  # fmt: skip
    whole = {
        "after": "the defaults",
        "after+moves": "after+moves, the defaults with kinematic manoeuvres on",
    }
    label = " and ".join(whole[v] for v in sorted(used))
    head = (
        f"| figure | before (levers off) | after (whole runs: {label}) | target | met |\n"
        "|---|---|---|---|---|\n"
    )
    lines = []
    for name, before, after, op, target, u in rows:
        if after is None:
            met = "not measured"
        else:
            ok = after >= target if op == ">=" else after <= target
            met = "yes" if ok else f"no: {after / target:.1f}x the target"
        b = "-" if before is None else f"{before:g}{u}"
        a = "-" if after is None else f"{after:g}{u}"
        lines.append(f"| {name} | {b} | {a} | {op} {target:g}{u} | {met} |")
    return head + "\n".join(lines) + f"\n\nThe validation design: {design_line}.\n"


def design_line(design_csv: str | Path) -> str:
    """The validation design's estimate (experiments/physics/design_estimate.py) from its CSV."""
    import csv
    import importlib.util

    script = Path(__file__).resolve().parents[1] / "experiments" / "physics" / "design_estimate.py"
    spec = importlib.util.spec_from_file_location("design_estimate", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with Path(design_csv).open(newline="") as fh:
        return mod.estimate(list(csv.DictReader(fh)))


def design_from_cost(cost: list[dict], seeds: int = 20, workers: int = 2) -> str:
    """The validation design's wall estimated from the seed-0 cost runs alone (when one seed of
    every configuration was not run through the sweep): each of the exploration part's 10
    physics configurations at its measured CPU (2 and 4 rovers: the mean of their neighbours),
    the terrain part's 6 configurations it does not share with it at the 3- and 5-rover
    exploration runs' CPU, the anomaly part's 8 physics configurations at the rugged 5-rover
    run's. A model, not a measurement: the table says which."""
    after = {r["run"]: r["cpu_s"] for r in cost if r["variant"] in ("after", "after+moves")}
    need = [f"{s}{n}" for s in ("base", "rendezvous") for n in (1, 3, 5)] + ["anomaly5"]
    missing = [n for n in need if n not in after]
    if missing:
        return f"not estimated (no seed-0 cost run of {', '.join(missing)})"
    explore = 0.0
    for s in ("base", "rendezvous"):
        one, three, five = after[f"{s}1"], after[f"{s}3"], after[f"{s}5"]
        explore += one + three + five + (one + three) / 2 + (three + five) / 2
    # both radios range-only: base and rendezvous at 3 and 5 rovers; the data-only sight arm:
    # rendezvous at 3 and 5
    terrain = sum(after[f"{s}{n}"] for s in ("base", "rendezvous") for n in (3, 5))
    terrain += after["rendezvous3"] + after["rendezvous5"]
    anomaly = 8 * after["anomaly5"]
    cpu = explore + terrain + anomaly
    return (
        f"estimated from the seed-0 cost runs above (a model: 2- and 4-rover runs as the mean "
        f"of their neighbours, the terrain part's 6 own configurations as the exploration "
        f"runs with as many rovers, the 8 anomaly configurations as the rugged 5-rover run): "
        f"{cpu:.0f} s of CPU per seed, {seeds} seeds on {workers} workers: "
        f"{seeds * cpu / workers / 3600:.1f} h of wall (target 2 h)"
    )


def write_targets_docs(cost_json: str, states_json: str, design_csv: str) -> None:
    """``cost_json``: one cost file or several, comma-separated (a later file's row of a run
    and variant replaces an earlier one's); ``design_csv``: the one-seed design runs
    (design_estimate.py), or ``model`` for :func:`design_from_cost`."""
    from marsbullet.core.docblocks import write_block

    # several cost files: a later file's row of a (run, variant) replaces an earlier one's
    rows = {}
    for name in cost_json.split(","):
        for r in json.loads(Path(name).read_text())["cost"]:
            rows[(r["run"], r["variant"])] = r
    cost = list(rows.values())
    states = json.loads(Path(states_json).read_text())["states"]
    line = design_from_cost(cost) if design_csv == "model" else design_line(design_csv)
    docs = Path(__file__).resolve().parents[1] / "docs" / "physics.md"
    write_block(docs, TARGETS_WHO, targets_markdown(cost, states, line))


__all__ = [
    "LEVERS_OFF",
    "RUNS",
    "cost_main",
    "cost_markdown",
    "cost_run",
    "design_from_cost",
    "design_line",
    "states_markdown",
    "states_table",
    "targets_markdown",
    "variant",
    "write_cost_docs",
    "write_states_docs",
    "write_targets_docs",
]
