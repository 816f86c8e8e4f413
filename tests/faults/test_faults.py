"""Fault schedules: grammar, determinism, real data loss, and the brain coping in bounded time."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from marsbullet.bodies.grid.exploration import GridExplorationBody
from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig
from marsbullet.core.config import validate
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams
from marsbullet.episode import Hook, run_episode
from marsbullet.episode.exploration import ExplorationEpisode
from marsbullet.faults.hooks import FaultHook, FaultyLinks
from marsbullet.faults.spec import parse_fault, parse_faults
from marsbullet.missions import exploration
from marsbullet.sweep import parse_sweep

SMALL = {"map": "random", "size": (30, 30), "robots": 2, "connection_time": 100.0}


def _run(seed: int = 1, hooks=(), **params):
    return exploration.run(validate(exploration.Params, {**SMALL, **params}), seed, hooks)


class Probe(Hook):
    """Keeps events, and calls ``at(episode, tick)`` before every tick."""

    def __init__(self, at=None) -> None:
        self.events = []
        self.at = at

    def on_event(self, episode, event) -> None:
        self.events.append(event)

    def before_tick(self, episode, tick) -> None:
        if self.at is not None:
            self.at(episode, tick)


# ---------------------------------------------------------------- grammar


def test_specs_parse():
    assert parse_fault("lose:1@300").robot == 1
    s = parse_fault("lose:any@10-20")
    assert (s.robot, s.t0, s.t1) == (-1, 10, 20)
    assert parse_fault("dropout:0.25").p == 0.25
    b = parse_fault("burst:0.05,0.4")
    assert (b.p, b.q) == (0.05, 0.4)
    assert (parse_fault("base-down:5-9").t0, parse_fault("base-down:5-9").t1) == (5, 9)
    st = parse_fault("stall:0@40+25", body="physics")
    assert (st.robot, st.t0, st.duration) == (0, 40, 25)


@pytest.mark.parametrize(
    "spec",
    [
        "explode:1@3",
        "lose:1",
        "lose:5@10",  # no robot 5 in a team of 2
        "lose:0@0",
        "lose:0@30-10",
        "dropout:1.5",
        "dropout:x",
        "burst:0.1",
        "burst:0.1,0",
        "base-down:9-5",
        "stall:0@5+10",  # grid body
        "stall:0@5",
    ],
)
def test_bad_specs_name_faults(spec):
    with pytest.raises(InputError) as err:
        validate(exploration.Params, {**SMALL, "faults": [spec]})
    assert err.value.field == "faults" and spec in err.value.message


def test_one_link_model_per_run():
    with pytest.raises(InputError, match="at most one"):
        parse_faults(["dropout:0.1", "burst:0.1,0.5"])


def test_cli_bad_fault_exits_2_naming_the_flag():
    proc = subprocess.run(
        [sys.executable, "-m", "marsbullet.cli.main", "explore", "--fault", "lose:x@1"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "--fault" in proc.stderr and "Traceback" not in proc.stderr


def test_sweep_validates_faults_before_running():
    text = 'command = "explore"\nseeds = 1\n[grid]\nfaults = [[], ["dropout:2"]]\n'
    with pytest.raises(InputError) as err:
        parse_sweep(text)
    assert "faults" in err.value.field


# ---------------------------------------------------------------- records


def test_fault_free_records_have_zero_fault_keys_and_unchanged_params():
    rec = _run()
    assert rec["faults"] == [] and rec["lost_robots"] == []
    assert rec["lost_unique_data"] == rec["cells_lost"] == rec["dropped_links"] == 0
    assert rec["extra_moves_after_loss"] == 0 and rec["stall_reason"] == ""
    assert "faults" not in rec["params"]  # run keys of fault-free sweeps are unchanged


def test_same_seed_and_faults_same_record():
    faults = ["lose:any@20-80", "burst:0.1,0.3", "base-down:30-60"]
    a = _run(3, strategy="base", robots=3, faults=faults)
    b = _run(3, strategy="base", robots=3, faults=faults)
    assert a == b
    assert a["faults"] == faults and len(a["lost_robots"]) == 1 and a["dropped_links"] > 0
    c = _run(3, strategy="base", robots=3, faults=["lose:any@20-80", "dropout:0.3"])
    assert c != a


def test_dropout_drops_links_at_its_rate():
    class Up:
        def position(self, k):
            return 0

        def short_link(self, a, b):
            return True

        long_link = short_link

    links = FaultyLinks(Up(), parse_faults(["dropout:0.3"]), np.random.default_rng(0))
    ups = [links.short_link(0, 1) for _ in range(20_000)]
    assert abs(1 - np.mean(ups) - 0.3) < 0.02 and links.dropped == ups.count(False)
    # Gilbert-Elliott: down a share P_BAD / (P_BAD + P_GOOD) of the time, in bursts
    links = FaultyLinks(Up(), parse_faults(["burst:0.05,0.2"]), np.random.default_rng(0))
    ups = np.array([links.long_link(0, BASE) for _ in range(40_000)])
    assert abs(1 - ups.mean() - 0.2) < 0.03
    runs = np.diff(np.flatnonzero(np.diff(ups.astype(int)) != 0))
    assert runs.mean() > 3  # bursts, not i.i.d. flips


# ---------------------------------------------------------------- real data loss


def _tiny(n_robots=2, strategy="rendezvous", connection_time=1e9):
    passable = np.ones((12, 12), dtype=bool)
    passable[3:9, 6] = False
    values = 1 + np.arange(144) % 4
    start = 6 * 12 + 2
    cfg = ExplorationConfig(strategy=strategy, connection_time=connection_time)
    rngs = [np.random.default_rng(k) for k in range(n_robots)]
    brain = ExplorationBrain(passable, np.ones(144), n_robots, start, cfg, values, rngs)
    body = GridExplorationBody((12, 12), n_robots, start, 2.0, 2.0, None)
    return brain, body


def test_lost_robots_unique_data_is_what_the_ledger_held_for_it_alone():
    brain, body = _tiny()
    seen = {}

    def look(episode, tick):
        if tick + 1 == 15:  # just before the loss at tick 15
            led = episode.brain.ledger
            alone = np.flatnonzero(led.holders == led.bit(1))
            seen["data"] = int(led.values[alone].sum())
            seen["cells"] = alone
            seen["moves"] = sum(r.moves for r in episode.brain.robots)

    fault = FaultHook(parse_faults(["lose:1@15"]), Streams(0), 2)
    episode = ExplorationEpisode(brain, body)
    outcome = run_episode(episode, [Probe(look), fault], max_ticks=5000)
    assert seen["data"] > 0 and len(seen["cells"]) > 0
    stats = brain.loss_stats()
    assert stats["lost_robots"] == [1]
    assert stats["lost_unique_data"] == seen["data"]  # exactly the ledger's count for it alone
    assert stats["cells_lost"] == len(seen["cells"])  # all of them accessible on this map
    assert stats["extra_moves_after_loss"] == sum(r.moves for r in brain.robots) - seen["moves"]
    assert not (brain.ledger.holders & brain.ledger.bit(1)).any()  # its copies are gone
    # the survivor had to see those cells again before the run could complete
    assert outcome.termination == "completed"
    assert brain.robots[0].knowledge.known[seen["cells"]].all()


def test_losing_every_robot_stalls_with_a_reason():
    rec = _run(robots=1, faults=["lose:0@10"])
    assert not rec["completed"] and rec["stalled"] and rec["termination"] == "stalled"
    assert rec["stall_reason"] == "every robot lost" and rec["steps"] == 10


# ---------------------------------------------------------------- the brain copes


def _long_meeting(seed: int):
    """A meeting of the fault-free run whose exchange comes at least 6 ticks after agreeing."""
    probe = Probe()
    _run(seed, hooks=[probe], strategy="rendezvous")
    events = probe.events
    for i, e in enumerate(events):
        if e.kind == EventKind.MEETING_AGREED:
            met = next(x for x in events[i:] if x.kind == EventKind.EXCHANGE)
            if met.tick >= e.tick + 6:
                return e
    raise AssertionError("no long meeting in this run")


def test_lost_partner_mid_meeting_the_other_aborts_by_its_deadline():
    agreed = _long_meeting(2)
    survivor, partner = agreed.robot, agreed.partner
    deadline = {}

    def look(episode, tick):
        if tick + 1 == agreed.tick + 2:
            deadline["tick"] = episode.brain.robots[survivor].meeting_deadline

    probe = Probe(look)
    rec = _run(
        2, hooks=[probe], strategy="rendezvous", faults=[f"lose:{partner}@{agreed.tick + 2}"]
    )
    aborts = [
        e
        for e in probe.events
        if e.kind == EventKind.MEETING_ABORTED and e.robot == survivor and e.tick > agreed.tick
    ]
    assert aborts, "the survivor never gave up on its lost partner"
    assert aborts[0].tick <= deadline["tick"] + 1  # the first tick past the deadline at latest
    assert rec["lost_robots"] == [partner] and rec["completed"]
    assert rec["termination"] == "completed"
    # it went on exploring after the abort
    assert rec["aborted_meetings"] >= 1


def test_base_outage_robots_resume_exploring_and_the_run_completes():
    probe = Probe()
    rec = _run(4, hooks=[probe], strategy="base", faults=["base-down:1-400"])
    gave_up = [e for e in probe.events if e.kind == EventKind.MEETING_ABORTED and e.partner == BASE]
    assert gave_up, "no robot waited at the silent base"
    assert all(e.tick <= 400 for e in gave_up)
    assert not [e for e in probe.events if e.kind == EventKind.EXCHANGE and e.tick <= 400]
    assert rec["completed"] and rec["termination"] == "completed" and rec["dropped_links"] > 0
    # a robot that gave up explored again: it entered new cells afterwards (the run went on)
    assert rec["steps"] > min(e.tick for e in gave_up) + ExplorationConfig().base_wait
