"""Blocked reports are retried, not learnt forever; given-up cells leave the completion count."""

from __future__ import annotations

import numpy as np

from marsbullet.brain.exploration.body import Report
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig
from marsbullet.brain.exploration.recorder import metrics
from marsbullet.episode import Hook, run_episode
from marsbullet.episode.exploration import ExplorationEpisode
from tests.episode.fake_body import FakeExplorationBody


def _episode(shape, start, walls, strategy="none", n_robots=1):
    h, w = shape
    passable = np.ones(shape, dtype=bool)  # the brain's map says every cell is drivable
    rngs = [np.random.default_rng(k) for k in range(n_robots)]
    brain = ExplorationBrain(
        passable, np.ones(h * w), n_robots, start, ExplorationConfig(strategy=strategy),
        np.ones(h * w), rngs,
    )  # fmt: skip
    body = FakeExplorationBody(shape, n_robots, start, radius=1, walls=walls)
    return ExplorationEpisode(brain, body), brain, body


class ClearWallAfterFirstBlock(Hook):
    """The wall is only there the first time (a rover that failed once may succeed later)."""

    def __init__(self, body: FakeExplorationBody) -> None:
        self.body = body

    def on_event(self, episode, event) -> None:
        if event.kind.value == "blocked":
            self.body.walls.clear()


def test_a_cell_blocked_once_is_retried_and_entered_later():
    # a 1 x 9 corridor from the start (cell 4): cell 6 blocks once, then is drivable
    episode, brain, body = _episode((1, 9), 4, walls=[6])
    entered = []
    orig = brain.entered

    def spy(k, cell, sensed):
        entered.append(cell)
        orig(k, cell, sensed)

    brain.entered = spy
    outcome = run_episode(episode, [ClearWallAfterFirstBlock(body)], max_ticks=500)
    assert outcome.termination.value == "completed"
    assert brain.counters.blocked == 1
    assert 6 in entered and 7 in entered  # retried after the cooldown, then crossed
    rec = metrics(brain, outcome.ticks)
    assert rec["unreachable_cells"] == 0 and rec["completed"]


def test_a_cell_that_stays_blocked_is_given_up_and_what_lies_behind_it_too():
    # the same corridor, cell 6 never drivable: given up after block_retries failures
    episode, brain, _ = _episode((1, 9), 4, walls=[6])
    outcome = run_episode(episode, max_ticks=1000)
    assert outcome.termination.value == "completed"
    assert brain.counters.blocked == ExplorationConfig().block_retries
    rec = metrics(brain, outcome.ticks)
    # cell 6 itself, and cells 7 and 8 behind it (never seen with a sensing radius of 1)
    assert rec["unreachable"] == {"blocked_after_retries": 1, "behind_blocked": 2}
    assert rec["unreachable_cells"] == 3
    assert rec["cells_seen"] == 7  # 0..6: cell 6 was seen, only entering it failed


def test_a_walled_in_pocket_ends_completed_with_the_pocket_unreachable():
    # 7 x 7 map, start at the centre; the pocket cell (6, 6) in the corner is ringed by walls
    w = 7
    ring = [5 * w + 5, 5 * w + 6, 6 * w + 5]
    episode, brain, _ = _episode((w, w), 3 * w + 3, walls=ring, n_robots=2)
    outcome = run_episode(episode, max_ticks=2000)
    assert outcome.termination.value == "completed"
    rec = metrics(brain, outcome.ticks)
    assert rec["unreachable"]["blocked_after_retries"] == 3
    assert rec["unreachable"]["behind_blocked"] == 1  # the pocket
    assert not brain.stalled


def test_yielded_reports_leave_the_cell_drivable():
    episode, brain, _ = _episode((1, 9), 4, walls=[])
    episode.start()
    brain.path(0, 4)
    plan = list(brain.robots[0].path)
    brain.yielded(0, plan[0])
    assert list(brain.robots[0].path) == plan  # the plan stands
    assert brain.robots[0].avoid is None and brain.counters.blocked == 0
    assert Report.YIELDED.value == "yielded"


def test_endless_giving_way_makes_the_rover_go_round_without_learning_terrain():
    # a 5 x 9 field: robot 0 keeps giving way at the start; after yield_limit yields it
    # leaves its next cell out for a cooldown and re-plans, and nothing is given up
    episode, brain, _ = _episode((5, 9), 22, walls=[])
    episode.start()
    brain.path(0, 22)
    nxt = brain.robots[0].path[0]
    limit = brain.config.yield_limit
    for _ in range(limit - 1):
        brain.yielded(0, nxt, 22)
    assert brain.robots[0].path[0] == nxt and brain.robots[0].avoid is None  # still waiting
    brain.yielded(0, nxt, 22)
    r = brain.robots[0]
    assert r.avoid is not None and r.avoid[nxt] and r.failures == {}
    assert not r.path or r.path[0] != nxt  # re-planned round it
    assert brain.counters.blocked == 0 and not brain.given_up.any()
    brain.entered(0, brain.path(0, 22)[0], np.array([], dtype=np.int64))
    assert r.yields == 0  # entering a cell resets the count


def _agreed_meeting(meeting_pair: bool) -> tuple[list[int], list[int], int]:
    passable = np.ones((1, 12), dtype=bool)
    cfg = ExplorationConfig(strategy="rendezvous", connection_time=1, meeting_pair=meeting_pair)
    rngs = [np.random.default_rng(k) for k in range(2)]
    brain = ExplorationBrain(passable, np.ones(12), 2, 2, cfg, np.ones(12), rngs)
    body = FakeExplorationBody((1, 12), 2, 2)
    body.cells = [2, 9]
    for k in range(2):
        brain.sense(k, np.arange(12))  # both know the whole line
    brain.communicate(1, body)
    a, b = brain.robots
    assert a.partner == 1 and b.partner == 0
    return list(a.path), list(b.path), a.meeting_cell


def test_meeting_pair_stops_the_partner_next_to_the_meeting_cell():
    path_a, path_b, cell = _agreed_meeting(meeting_pair=True)
    ends = {path_a[-1] if path_a else 2, path_b[-1] if path_b else 9}
    assert len(ends) == 2 and cell in ends and max(ends) - min(ends) == 1
    path_a, path_b, cell = _agreed_meeting(meeting_pair=False)  # the grid: one meeting cell
    assert path_a[-1] == path_b[-1] == cell


def test_a_robot_standing_in_a_left_out_cell_still_plans_from_it():
    # a rover cutting a corner can end up inside a cell it gave up; it must not be stranded
    episode, brain, _ = _episode((1, 9), 4, walls=[])
    episode.start()
    brain.sense(0, np.arange(9))
    r = brain.robots[0]
    for _ in range(ExplorationConfig().block_retries):
        r.path.extend([5, 6])
        brain.blocked(0, 4)  # cell 5 given up
    assert brain.given_up[5]
    assert brain.planner.route(5, 4, brain.safe(r, 5)) == [5, 4]


class OneWayCell(Hook):
    """The first cell the rover drives into from the start (cell 4) can be driven into but not
    back out of: once the rover is past it, it blocks (a pocket it cannot leave)."""

    def __init__(self, body: FakeExplorationBody) -> None:
        self.body = body
        self.cell: int | None = None

    def after_tick(self, episode, tick) -> None:
        here = self.body.cells[0]
        if self.cell is None and here != 4:
            self.cell = here
        elif self.cell is not None and abs(here - 4) > 1:
            self.body.walls.add(self.cell)


def test_a_rover_stranded_in_a_pocket_parks_keeping_its_data_and_a_lone_rover_stalls_at_once():
    # 1 x 12 corridor, start at cell 4: the rover leaves the start to one side, explores it,
    # then cannot get back to the unseen cells on the other side (nor to the landing site)
    episode, brain, body = _episode((1, 12), 4, walls=[])
    events = []

    class Log(Hook):
        def on_event(self, episode, event):
            events.append(event)

    one_way = OneWayCell(body)
    outcome = run_episode(episode, [one_way, Log()], max_ticks=2000)
    assert outcome.termination.value == "stalled"
    assert brain.stall_reason() == "every robot stranded"
    assert brain.loss_stats()["stranded_robots"] == [0]
    assert brain.loss_stats()["lost_robots"] == [] and brain.lost_unique_data() == 0
    assert brain.mode(0).value == "stranded" and brain.active_robots() == []
    # what it saw still counts: its side of the corridor and the start's neighbours
    assert brain.accessible_seen == (6 if one_way.cell < 4 else 9)
    kinds = [e.kind.value for e in events]
    assert kinds.count("blocked") == brain.config.block_retries
    assert kinds[-1] == "stranded"
    stranded = events[-1]
    assert abs(stranded.cell - one_way.cell) == 1 and abs(stranded.cell - 4) == 2
    last_block = [e.tick for e in events if e.kind.value == "blocked"][-1]
    # at once: not through the 100-tick no-progress safety net
    assert stranded.tick - last_block < brain.config.stall_ticks // 2
    assert body._halted[0]  # the body was told to stop it


def test_a_rover_with_a_retry_pending_is_not_stranded():
    # the same pocket, stopped after the first blocked report: cell 5 comes back after the
    # cooldown, so the rover is not written off yet
    episode, brain, body = _episode((1, 12), 4, walls=[])

    class StopAtFirstBlock(Hook):
        def on_event(self, episode, event):
            if event.kind.value == "blocked":
                self.tick = event.tick

    stop = StopAtFirstBlock()
    hooks = [OneWayCell(body), stop]
    episode.start()
    tick = 0
    while not hasattr(stop, "tick"):
        tick += 1
        episode.tick(tick)
        for e in brain.drain_events():
            stop.on_event(episode, e)
        hooks[0].after_tick(episode, tick)
    episode.tick(tick + 1)
    assert not brain.is_lost(0) and brain.loss_stats()["stranded_robots"] == []
