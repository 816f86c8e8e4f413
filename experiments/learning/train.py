"""Train a LinearPolicy for the exploration env on the grid body with CMA-ES (``cma``).

    pip install '.[learn]'
    python experiments/learning/train.py [--seed 1] [--generations 40] [--budget-min 18]

Writes output/policy_seed<N>.json (the weights, the settings, the wall time) and
output/training_seed<N>.csv (one row per generation) for CMA-ES seed N; the example trains one
policy per seed of ``settings.TRAINING_SEEDS``. Training stops after ``--generations`` or once
``--budget-min`` minutes of wall time have passed (20 minutes on 2 cores at most, the example's
budget). The objective is the env's own return (docs/learning.md): the sum over agents and steps
of the rewards, averaged over the training maps.
"""

from __future__ import annotations

import argparse
import csv
import json
import resource
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import cma
import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
import settings

from marsbullet.core.seeding import Streams
from marsbullet.envs import ExplorationEnv
from marsbullet.envs.policies import LinearPolicy, play


def mean_return(weights: list[float]) -> float:
    """The policy's mean return over the training maps (a worker's task)."""
    env = ExplorationEnv(**settings.ENV)
    policy = LinearPolicy(weights)
    rets = [play(env, s, policy, Streams(s).rng("unused")) for s in settings.TRAIN_SEEDS]
    env.close()
    return float(np.mean(rets))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=settings.GENERATIONS)
    parser.add_argument("--popsize", type=int, default=settings.POPSIZE)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--budget-min", type=float, default=18.0)
    parser.add_argument("--seed", type=int, default=1, help="the CMA-ES seed (default 1)")
    args = parser.parse_args()
    settings.OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    es = cma.CMAEvolutionStrategy(
        list(settings.X0),
        settings.SIGMA0,
        {"seed": args.seed, "popsize": args.popsize, "maxiter": args.generations, "verbose": -9},
    )
    rows = []
    x0_return = mean_return(list(settings.X0))
    with ProcessPoolExecutor(args.workers) as pool:
        while not es.stop() and time.perf_counter() - t0 < 60 * args.budget_min:
            xs = es.ask()
            rets = list(pool.map(mean_return, [list(map(float, x)) for x in xs]))
            es.tell(xs, [-r for r in rets])  # cma minimises
            rows.append(
                {
                    "generation": es.countiter,
                    "best_return": max(rets),
                    "mean_return": float(np.mean(rets)),
                    "sigma": float(es.sigma),
                    "elapsed_s": round(time.perf_counter() - t0, 1),
                }
            )
            print(
                f"gen {es.countiter:3d}  best {max(rets):8.1f}  mean {np.mean(rets):8.1f}  "
                f"sigma {es.sigma:.3f}  {rows[-1]['elapsed_s']:.0f} s",
                file=sys.stderr,
            )
    best = list(map(float, es.result.xfavorite))  # the distribution's mean: less noise-fitted
    best_return = mean_return(best)
    if best_return < max(r["best_return"] for r in rows):
        best = list(map(float, es.result.xbest))
        best_return = mean_return(best)
    wall = time.perf_counter() - t0
    # CPU seconds of this process and its (finished) workers: the machine is shared
    cpu = sum(
        getattr(resource.getrusage(who), f)
        for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
        for f in ("ru_utime", "ru_stime")
    )
    with open(settings.OUT / f"training_seed{args.seed}.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    out = {
        "policy": LinearPolicy(best).to_json(),
        "train_return": round(best_return, 3),
        "start_return": round(x0_return, 3),
        "env": {k: list(v) if isinstance(v, tuple) else v for k, v in settings.ENV.items()},
        "train_seeds": list(settings.TRAIN_SEEDS),
        "generations": es.countiter,
        "popsize": args.popsize,
        "evaluations": es.countevals,
        "workers": args.workers,
        "wall_s": round(wall, 1),
        "cpu_s": round(cpu, 1),
        "budget_min": args.budget_min,
        "cma_version": cma.__version__,
        "cma_seed": args.seed,
    }
    settings.policy_file(args.seed).write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({k: out[k] for k in ("train_return", "start_return", "wall_s", "cpu_s")}))


if __name__ == "__main__":
    main()
