"""The episode loop: hook order, termination decided once, events, lost robots (fake body)."""

from __future__ import annotations

import numpy as np
import pytest

from marsbullet.brain.events import EventKind
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig
from marsbullet.episode import Hook, Termination, run_episode
from marsbullet.episode.exploration import ExplorationEpisode, ExplorationRecorder
from marsbullet.episode.hooks import EventLog
from tests.episode.fake_body import FakeExplorationBody

W = H = 9
START = 4 * W + 4


def _episode(n=2, walls=(), lose_at=None, strategy="none", threshold=400.0):
    passable = np.ones((H, W), bool)
    brain = ExplorationBrain(
        passable,
        np.ones(W * H),
        n,
        START,
        ExplorationConfig(strategy=strategy, connection_time=threshold),
        np.ones(W * H, dtype=np.int64),
        [np.random.default_rng(k) for k in range(n)],
    )
    body = FakeExplorationBody((H, W), n, START, walls=walls, lose_at=lose_at)
    return ExplorationEpisode(brain, body)


class Calls(Hook):
    def __init__(self):
        self.calls = []

    def on_start(self, episode):
        self.calls.append(("start",))

    def before_tick(self, episode, tick):
        self.calls.append(("before", tick))

    def after_tick(self, episode, tick):
        self.calls.append(("after", tick))

    def on_event(self, episode, event):
        self.calls.append(("event", event.kind))

    def on_end(self, episode, outcome):
        self.calls.append(("end", outcome.termination, outcome.ticks))


def test_hooks_run_in_order_and_termination_is_decided_once():
    ep = _episode()
    hook = Calls()
    outcome = run_episode(ep, [hook])
    assert outcome.termination is Termination.COMPLETED
    assert hook.calls[0] == ("start",)
    assert hook.calls[-1] == ("end", Termination.COMPLETED, outcome.ticks)
    ticks = [c for c in hook.calls if c[0] in ("before", "after")]
    expected = [(p, t) for t in range(1, outcome.ticks + 1) for p in ("before", "after")]
    assert ticks == [(p, t - 1 if p == "before" else t) for p, t in expected]
    # the body heard start, then per tick one command per robot before each advance
    calls = ep.body.calls
    assert calls[0] == "start" and calls[1:4] == ["command0", "command1", "advance"]


def test_max_ticks_ends_the_run_and_says_so():
    outcome = run_episode(_episode(), max_ticks=3)
    assert outcome.termination is Termination.MAX_TICKS and outcome.ticks == 3


def test_a_hook_that_overrides_nothing_is_never_called():
    class Silent(Hook):
        def __getattribute__(self, name):
            if name in ("before_tick", "after_tick", "on_event", "on_start", "on_end"):
                raise AssertionError(f"{name} called")
            return super().__getattribute__(name)

    assert run_episode(_episode(), [Silent()]).termination is Termination.COMPLETED


def test_recorder_is_a_hook_and_matches_the_brain():
    ep = _episode()
    rec = ExplorationRecorder(every=5)
    outcome = run_episode(ep, [rec])
    out = rec.record(ep)
    assert out["steps"] == outcome.ticks and out["termination"] == "completed"
    assert out["completed"] and out["cells_seen"] == W * H
    assert rec.ticks[:2] == [0, 5] and rec.ticks[-1] == outcome.ticks
    assert len(out["mean_unique_data"]) == len(rec.ticks) == len(out["series"]["accessible_seen"])


def test_blocked_and_lost_reports_become_events_and_a_lost_robot_is_halted():
    walls = [START + 1, START - 1, START + W, START - W]
    ep = _episode(walls=walls, lose_at={1: 3})
    log = EventLog()
    outcome = run_episode(ep, [log], max_ticks=200)
    kinds = [e.kind for e in log.events]
    assert EventKind.BLOCKED in kinds and EventKind.LOST in kinds
    lost = next(e for e in log.events if e.kind is EventKind.LOST)
    assert lost.robot == 1 and lost.tick == 3
    assert ep.brain.is_lost(1) and ep.brain.active_robots() == [0]
    assert ep.body._halted[1]
    assert outcome.termination is Termination.COMPLETED  # robot 0 went round the walls


def test_exchanges_are_reported_with_their_partner():
    ep = _episode(strategy="base", threshold=5)
    log = EventLog()
    run_episode(ep, [log], max_ticks=500)
    ex = [e for e in log.events if e.kind is EventKind.EXCHANGE]
    assert ex and all(e.partner == -1 for e in ex)  # with the base station
    assert ep.brain.stats()["exchanges"] == len(ex)


def test_negative_max_ticks_is_refused():
    with pytest.raises(ValueError, match="max_ticks"):
        run_episode(_episode(), max_ticks=-1)
