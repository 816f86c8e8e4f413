"""``meeting = link``: rendezvous partners stop on a pair of cells where the data link is
predicted up (docs/radio.md "Meeting points")."""

from __future__ import annotations

import itertools
import math

import numpy as np

from marsbullet.brain.events import EventKind
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig
from marsbullet.cli.main import main
from marsbullet.episode import Hook, run_episode
from marsbullet.missions.exploration import Params, planned_link, prepare

W = H = 12


def _brain(predict, meeting_range: float = 2.0, pair: bool = False) -> ExplorationBrain:
    """Two robots on an open, fully known 12 x 12 map."""
    passable = np.ones((H, W), dtype=bool)
    config = ExplorationConfig(meeting="link", meeting_range=meeting_range, meeting_pair=pair)
    brain = ExplorationBrain(
        passable,
        np.ones(W * H),
        2,
        5 * W + 5,
        config,
        np.ones(W * H, dtype=np.int64),
        [np.random.default_rng(k) for k in range(2)],
        kernels="numpy",
        meeting_link=predict,
    )
    for r in brain.robots:
        r.knowledge.known[:] = True
        r.knowledge.safe[:] = True
    return brain


def _cell(x: int, y: int) -> int:
    return y * W + x


def _column_radio(a: int, b: int) -> bool:
    """A made-up radio: up only between vertical neighbours (same column, one row apart)."""
    return a % W == b % W and abs(a // W - b // W) == 1


def test_a_link_meeting_is_the_best_pair_the_link_allows():
    brain = _brain(_column_radio)
    r, p = brain.robots
    here, there = _cell(1, 5), _cell(10, 5)
    a, b, route_r, route_p = brain.strategy.agree_meeting(r, p, here, there)
    assert _column_radio(a, b)  # so not the paper's one cell, nor the nearest pair in range
    assert route_r[0] == here and route_r[-1] == a
    assert route_p[0] == there and route_p[-1] == b
    # no pair of an offered cell and a cell the partner reaches does better (exhaustive)
    offers = {c: i for i, c in enumerate(route_r)}  # the requester's route is its offer list
    dist = brain.planner.moves_from(there, p.knowledge.safe)
    got = (max(len(route_r) - 1, len(route_p) - 1), len(route_r) + len(route_p) - 2)
    best = min(
        (max(i, int(dist[c])), i + int(dist[c]))
        for (o, i), c in itertools.product(offers.items(), range(W * H))
        if _column_radio(o, c)
    )
    assert got <= best


def test_no_pair_with_a_link_declines_the_meeting():
    brain = _brain(lambda a, b: False)
    r, p = brain.robots
    assert brain.strategy.agree_meeting(r, p, _cell(1, 5), _cell(10, 5)) is None


def test_rovers_that_fill_a_cell_never_share_one():
    brain = _brain(lambda a, b: True, pair=True)
    r, p = brain.robots
    a, b, _, _ = brain.strategy.agree_meeting(r, p, _cell(1, 5), _cell(10, 5))
    assert a != b and math.hypot(a % W - b % W, a // W - b // W) <= 2.0


class _Meetings(Hook):
    def __init__(self) -> None:
        self.pairs: list[tuple[int, int]] = []

    def on_event(self, episode, event) -> None:
        if event.kind is EventKind.MEETING_AGREED:
            self.pairs.append((event.cell, event.value))


def _wall_map(tmp_path) -> str:
    """16 x 16, a wall of level-5 boulder blocks (0.8-1.0 m) at x = 11, open round its end."""
    hazard = np.ones((16, 16), dtype=np.int64)
    hazard[3:, 11] = 5
    np.save(tmp_path / "wall.npy", hazard)
    return str(tmp_path / "wall.npy")


def _wall_run(tmp_path, hooks=()):
    params = Params(
        map=_wall_map(tmp_path),
        robots=4,
        strategy="rendezvous",
        connection_time=10,
        radio="ray",
        meeting="link",
    )
    prepared = prepare(params, 0, hooks=list(hooks))
    body, brain = prepared.episode.body, prepared.episode.brain
    return prepared, brain, planned_link(body.links, 16, params.short_range)


def test_a_link_meeting_is_never_planned_across_a_wall_the_ray_cannot_pass(tmp_path):
    """Partners 2 cells apart on either side of the wall: in range, but the run's own ray
    model says no link; the meeting the brain plans has one."""
    prepared, brain, predict = _wall_run(tmp_path)
    with prepared:
        here, there = 8 * 16 + 10, 8 * 16 + 12
        assert not predict(here, there)  # the wall cuts the ray between them
        asked = []  # every prediction the brain asks for, and the answer

        def counted(a: int, b: int) -> bool:
            asked.append(predict(a, b))
            return asked[-1]

        brain.strategy.meeting_link = counted
        r, p = brain.robots[:2]
        for robot in (r, p):
            robot.knowledge.known[:] = True
            robot.knowledge.safe[:] = brain.passable
        a, b, route_r, route_p = brain.strategy.agree_meeting(r, p, here, there)
    assert predict(a, b) and (a, b) != (here, there)  # round the wall's end, or one side
    assert False in asked  # the pairs across the wall were asked and turned down
    assert route_r[-1] == a and route_p[-1] == b


def test_every_link_meeting_of_a_run_has_its_predicted_link(tmp_path):
    hook = _Meetings()
    prepared, _, predict = _wall_run(tmp_path, [hook])
    with prepared:
        run_episode(prepared.episode, prepared.hooks, prepared.max_ticks)
    assert len(hook.pairs) >= 5
    assert all(predict(a, b) for a, b in hook.pairs)
    assert any(a != b for a, b in hook.pairs)  # meetings at range happen


def test_paper_meetings_leave_the_record_as_it_was():
    from marsbullet.missions.exploration import run

    rec = run(Params(map="random", size=(16, 16), robots=2, strategy="rendezvous"), 0)
    assert "meeting" not in rec["params"]
    rec = run(Params(map="random", size=(16, 16), robots=2, meeting="link"), 0)
    assert rec["params"]["meeting"] == "link"


def test_an_unknown_meeting_exits_2_naming_the_flag(capfd):
    try:
        code = main(["explore", "--map", "random", "--size", "16x16", "--meeting", "nearby"])
    except SystemExit as exc:
        code = int(exc.code or 0)
    assert code == 2
    assert "--meeting" in capfd.readouterr().err


class _Links:
    """Robots on fixed cells; the data link is up only between neighbours (a body whose
    radio sees less than the plan predicted)."""

    def __init__(self, cells: dict[int, int]) -> None:
        self.cells = cells

    def position(self, k: int) -> int:
        return self.cells[k]

    def short_link(self, a: int, b: int) -> bool:
        ca, cb = self.cells[a], self.cells[b]
        return max(abs(ca % W - cb % W), abs(ca // W - cb // W)) <= 1

    def long_link(self, a: int, b: int) -> bool:
        return True

    def short_rate(self, a: int, b: int) -> float:
        return 0.0


def test_partners_on_their_cells_without_the_predicted_link_close_in():
    from collections import deque

    from marsbullet.brain.exploration.mission import Mode

    brain = _brain(lambda a, b: True, pair=True)
    r, p = brain.robots
    a, b = _cell(4, 5), _cell(6, 5)
    for robot, partner, cell in ((r, p, a), (p, r, b)):
        robot.mode, robot.partner, robot.meeting_cell = Mode.TO_MEETING, partner.rid, cell
        robot.meeting_deadline, robot.path = 100, deque()
    brain.communicate(1, _Links({0: a, 1: b}))
    assert list(r.path) == [_cell(5, 5)]  # robot 0 drives on, to stop next to robot 1
    assert not p.path and p.mode is Mode.TO_MEETING
