"""The rendezvous deadline: slack x the LONGER partner's planned travel + 20 ticks, for both."""

from __future__ import annotations

import numpy as np

from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Mode

W = H = 12


class _Links:
    """Both robots in long-range contact, at fixed cells."""

    def __init__(self, cells: dict[int, int]) -> None:
        self.cells = cells

    def position(self, rid: int) -> int:
        return self.cells[rid]

    def long_link(self, a: int, b: int) -> bool:
        return True

    def short_link(self, a: int, b: int) -> bool:
        return False


def test_the_meeting_deadline_follows_the_longer_route():
    brain = ExplorationBrain(
        np.ones((H, W), dtype=bool), np.ones(W * H), 2, 5 * W + 5, ExplorationConfig(),
        np.ones(W * H, dtype=np.int64), [np.random.default_rng(k) for k in range(2)],
        kernels="numpy",
    )  # fmt: skip
    r, p = brain.robots
    short = [5 * W + 1, 5 * W + 2, 5 * W + 3]  # 3 cells
    long = [5 * W + 11 - k for k in range(9)]  # 9 cells, to the same meeting cell's row
    brain.strategy.agree_meeting = lambda *args: (short[-1], long[-1], short, long)
    tick = 100
    for robot in (r, p):
        robot.mode = Mode.EXPLORE
    brain.strategy.request(r, tick, _Links({0: short[0], 1: long[0]}))
    slack = brain.config.meeting_slack
    assert r.mode is Mode.TO_MEETING and p.mode is Mode.TO_MEETING
    assert r.meeting_deadline == p.meeting_deadline == tick + int(slack * len(long)) + 20
    assert list(r.path) == short[1:] and list(p.path) == long[1:]
