"""The learning example's settings, shared by train.py, evaluate.py and report.py."""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "output"

# The training task: small generated rugged maps (a new map per seed), three rovers, the
# rendezvous protocol with a scaled-down threshold, so an episode takes ~0.1-0.3 s on the grid.
ENV = {
    "map": "random",
    "size": (20, 20),
    "robots": 3,
    "strategy": "rendezvous",
    "connection_time": 40.0,
    "max_steps": 1500,
}
TRAIN_SEEDS = tuple(range(1000, 1006))  # training maps; the evaluation uses others
EVAL_SEEDS = tuple(range(10))
# The paired grid-vs-physics task: smaller maps, since a physics tick is ~100 control periods
# of three rovers (a 20x20 map takes minutes per run on the physics body, 12x12 about one).
PAIRED_ENV = {**ENV, "size": (12, 12), "connection_time": 20.0, "max_steps": 600}
PAIRED_SEEDS = tuple(range(3))
GENERATIONS = 40
# CMA-ES seeds: training is replicated over them (one policy each, output/policy_seed<N>.json)
TRAINING_SEEDS = (1, 2, 3)
POPSIZE = 10
SIGMA0 = 0.5
# the nearest-frontier brain: score targets by -moves, never ask for a transfer early
X0 = (-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0)


def policy_file(seed: int) -> Path:
    """The policy trained with CMA-ES seed ``seed``."""
    return OUT / f"policy_seed{seed}.json"
