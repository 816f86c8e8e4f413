"""Learning-environment step overhead. Not a test: run by hand and report.

    python benchmarks/bench_envs.py [--repeats 5] [--robots 5] [--strategy rendezvous]

Runs the same exploration episodes (rugged 100x100 grid body) twice: through the run command
(the brain's own loop) and through :class:`marsbullet.envs.ExplorationEnv` with the scripted
nearest-frontier policy, which gives the same run record (checked here too). Reports, as
medians over ``--repeats`` seeds: the brain's time per tick, the env's time per tick, and the
env's overhead per env step (env time − the ticks it ran at the brain's rate) over the brain's
tick time. Target: overhead per env step <= 2x the brain's own tick time (5 agents).
Times are this process's CPU time (``time.process_time``): on a shared machine wall time
mostly measures the neighbours; the wall-clock ratio is printed too.
The anomaly env is timed the same way (one env step is one tick there).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from marsbullet.envs import AnomalyEnv, ExplorationEnv
from marsbullet.missions import anomaly, exploration


def nearest_policy(env: ExplorationEnv, obs: dict) -> dict:
    """Frontier target 0 for an agent that needs a goal, keep the plan otherwise."""
    return {
        a: 0 if o["action_mask"][0] and not env.brain.has_plan(env.possible_agents.index(a))
        else env.KEEP
        for a, o in obs.items()
        if a in env.agents
    }  # fmt: skip


def explore_once(kw: dict, seed: int) -> dict:
    w0, t0 = time.perf_counter(), time.process_time()
    ref = exploration.run(exploration.Params(**kw), seed)
    t_brain, w_brain = time.process_time() - t0, time.perf_counter() - w0
    env = ExplorationEnv(**kw)
    w0, t0 = time.perf_counter(), time.process_time()
    obs, _ = env.reset(seed=seed)
    steps = 0
    while env.agents:
        obs, *_ = env.step(nearest_policy(env, obs))
        steps += 1
    t_env, w_env = time.process_time() - t0, time.perf_counter() - w0
    same = json.dumps(env.record()) == json.dumps(ref)
    env.close()
    ticks = ref["steps"]
    tick = t_brain / ticks
    return {
        "ticks": ticks,
        "env_steps": steps,
        "brain_tick_ms": 1e3 * tick,
        "env_tick_ms": 1e3 * t_env / ticks,
        "overhead_per_step_in_ticks": (t_env - t_brain) / steps / tick,
        "wall_ratio": w_env / w_brain,
        "same_record": same,
    }


def anomaly_once(kw: dict, seed: int) -> dict:
    t0 = time.process_time()
    ref = anomaly.run(anomaly.Params(**kw), seed)
    t_brain = time.process_time() - t0
    env = AnomalyEnv(**kw)
    t0 = time.process_time()
    obs, _ = env.reset(seed=seed)
    k = 0
    while env.agents:
        acts = {}
        for a, o in obs.items():  # a fixed cheap policy: the first allowed move, rotating
            allowed = [i for i, m in enumerate(o["action_mask"]) if m]
            acts[a] = allowed[k % len(allowed)]
        k += 1
        obs, *_ = env.step(acts)
    t_env = time.process_time() - t0
    env.close()
    tick = t_brain / ref["steps"]
    return {
        "brain_tick_ms": 1e3 * tick,
        "env_tick_ms": 1e3 * t_env / ref["steps"],
        "overhead_per_step_in_ticks": (t_env - t_brain) / ref["steps"] / tick,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--robots", type=int, default=5)
    parser.add_argument("--strategy", default="rendezvous")
    args = parser.parse_args()
    kw = {"map": "rugged", "robots": args.robots, "strategy": args.strategy}
    explore_once({**kw, "map": "random", "size": (20, 20)}, 0)  # compile the kernels
    rows = [explore_once(kw, seed) for seed in range(args.repeats)]
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0] if k != "same_record"}
    print(f"exploration env, {args.robots} agents, {args.strategy}, rugged 100x100 grid body,")
    same = all(r["same_record"] for r in rows)
    print(f"CPU times, medians over {args.repeats} seeds (same record as the run command: {same})")
    print("| figure | median | min | max |")
    print("|---|---|---|---|")
    for key, value in med.items():
        lo, hi = min(r[key] for r in rows), max(r[key] for r in rows)
        print(f"| {key} | {value:.3f} | {lo:.3f} | {hi:.3f} |")
    ratio = med["env_tick_ms"] / med["brain_tick_ms"]
    print(f"env time per tick / brain time per tick: {ratio:.2f}")
    print(
        f"overhead per env step: {med['overhead_per_step_in_ticks']:.2f} brain ticks [target <= 2]"
    )
    akw = {"robots": args.robots, "steps": 100}
    rows = [anomaly_once(akw, seed) for seed in range(args.repeats)]
    print(f"\nanomaly env, {args.robots} agents, 100x100 grid, 100 steps (a step is a tick):")
    for key in rows[0]:
        vals = [r[key] for r in rows]
        print(f"  {key}: median {statistics.median(vals):.3f} (min {min(vals):.3f})")


if __name__ == "__main__":
    main()
