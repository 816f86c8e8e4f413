"""The paper's exploration study (Table I, Figs 6-7): both maps x both strategies x 1-5 robots x
min and max connectionTime x 20 seeds, on the grid body."""

from __future__ import annotations

import itertools
from typing import Any

from marsbullet.missions.exploration import CONNECTION_TIMES
from marsbullet.sweep import RunSpec

MAPS = ("flat", "rugged")
STRATEGIES = ("base", "rendezvous")
ROBOTS = (1, 2, 3, 4, 5)
SEEDS = 20

# Paper Table I: moves per cell seen, mean (std) over runs.
PAPER_TABLE_I: dict[str, dict[int, tuple[float, float]]] = {
    "rendezvous": {
        1: (0.25, 0.012),
        2: (0.22, 0.008),
        3: (0.19, 0.018),
        4: (0.20, 0.020),
        5: (0.18, 0.014),
    },
    "base": {
        1: (0.67, 0.015),
        2: (0.40, 0.029),
        3: (0.36, 0.018),
        4: (0.29, 0.027),
        5: (0.27, 0.030),
    },
}
# Table I is reported for one setting; the calibrated reproduction compares it with this one.
TABLE_I_MAP = "rugged"
TABLE_I_CONNECTION = "max"


def study_specs(
    seeds: int = SEEDS,
    maps: tuple[str, ...] = MAPS,
    robots: tuple[int, ...] = ROBOTS,
    extra: dict[str, Any] | None = None,
) -> list[RunSpec]:
    """Every run of the study, in a fixed order (seed innermost)."""
    specs = []
    for map_name, strategy, n, t in itertools.product(
        maps, STRATEGIES, robots, CONNECTION_TIMES.values()
    ):
        params = {
            "map": map_name,
            "strategy": strategy,
            "robots": n,
            "connection_time": t,
            **(extra or {}),
        }
        specs.extend(RunSpec("explore", params, seed) for seed in range(seeds))
    return specs


def study_sweep_text(seeds: int = SEEDS) -> str:
    """The study as sweep-file text (TOML) for the resumable sweep runner; the same runs, with
    the same keys, as :func:`study_specs` and ``experiments/sweeps/exploration.toml``."""
    times = ", ".join(repr(t) for t in CONNECTION_TIMES.values())
    return (
        'name = "exploration"\n'
        'description = "Paper Table I / Figs 6-7 (marsbullet reproduce)"\n'
        'command = "explore"\n'
        f"seeds = {seeds}\n\n"
        "[grid]\n"
        f"map = {list(MAPS)!r}\n".replace("'", '"')
        + f"strategy = {list(STRATEGIES)!r}\n".replace("'", '"')
        + f"robots = {list(ROBOTS)!r}\n"
        + f"connection_time = [{times}]\n"
    )


def connection_label(t: float) -> str:
    for label, value in CONNECTION_TIMES.items():
        if value == t:
            return label
    return f"{t:g}"
