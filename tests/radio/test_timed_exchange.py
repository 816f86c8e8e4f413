"""Timed exchanges (docs/radio.md): data moves at the link's rate, a dropped link moves a
part, and the part counts unit for unit in the ledger and in unique data at risk."""

from __future__ import annotations

import numpy as np
import pytest

from marsbullet.brain.events import BASE, EventKind
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Mode
from marsbullet.missions.exploration import Params, run

W = H = 8
START = 4 * W + 4


class Links:
    """A fake body: robots stand where they are put, the short link is up while ``up(tick)``,
    at ``rate`` bytes/s."""

    def __init__(self, rate: float, up=lambda tick: True) -> None:
        self.rate, self.up, self.tick = rate, up, 0
        self.cells = {0: START, 1: START + 1, BASE: START}

    def position(self, k: int) -> int:
        return self.cells[k]

    def short_link(self, a: int, b: int) -> bool:
        return self.up(self.tick)

    def long_link(self, a: int, b: int) -> bool:
        return True

    def short_rate(self, a: int, b: int) -> float:
        return self.rate


def brain(
    values: dict[int, int], unit_bytes: float = 1.0, tick: float = 1.0, strategy="rendezvous"
) -> ExplorationBrain:
    cell_values = np.ones(W * H, dtype=np.int64)
    for cell, v in values.items():
        cell_values[cell] = v
    config = ExplorationConfig(
        strategy=strategy, timed_exchanges=True, tick_seconds=tick, unit_bytes=unit_bytes
    )
    rngs = [np.random.default_rng(k) for k in range(2)]
    b = ExplorationBrain(
        np.ones((H, W), dtype=bool), np.ones(W * H), 2, START, config, cell_values, rngs,
        kernels="numpy",
    )  # fmt: skip
    b.sense(0, np.array(sorted(values), dtype=np.int64))  # robot 0 saw them: it alone holds them
    return b


def meet(b: ExplorationBrain) -> None:
    """Both robots at the meeting they agreed, partners of each other."""
    for k in (0, 1):
        r = b.robots[k]
        r.mode, r.partner, r.meeting_deadline = Mode.TO_MEETING, 1 - k, 10**6


def run_ticks(b: ExplorationBrain, links: Links, until_done: bool = True, limit: int = 1000):
    ticks = 0
    while ticks < limit:
        ticks += 1
        links.tick = ticks
        b.begin_tick(ticks)
        b.communicate(ticks, links)
        if until_done and b.robots[0].mode is not Mode.EXCHANGING:
            break
    return ticks


def test_n_bytes_at_r_bytes_per_second_take_n_over_r_seconds():
    values = {1: 4, 2: 4, 3: 3, 9: 2}  # 13 units
    b = brain(values, unit_bytes=1000.0, tick=2.0)  # 13 kB
    meet(b)
    ticks = run_ticks(b, Links(rate=1500.0))  # 3 kB a tick
    stats = b.transfer_stats()
    assert stats["exchange_seconds"] == pytest.approx(13_000 / 1500.0)
    assert ticks == 5  # 4 full ticks and a third of the fifth
    assert stats["bytes_moved"] == pytest.approx(13_000)
    assert stats["exchanges"] == 1 and stats["partial_exchanges"] == 0
    bit1 = int(b.ledger.bit(1))
    assert all(int(b.ledger.holders[c]) & bit1 for c in values)
    assert b.unique_data().tolist() == [0, 0] and not b.ledger.partial
    assert b.robots[0].mode is Mode.EXPLORE and b.robots[1].mode is Mode.EXPLORE
    assert [e.kind for e in b.drain_events()].count(EventKind.EXCHANGE) == 1


def test_a_link_that_drops_halfway_moves_half_and_the_rest_stays_at_risk():
    values = {1: 4, 2: 4, 3: 4}  # 12 units
    b = brain(values)
    meet(b)
    assert b.unique_data().tolist() == [12, 0]
    # 3 units a tick: up for ticks 1-2 (6 units: cell 1 whole, half of cell 2), then down
    run_ticks(b, Links(rate=3.0, up=lambda tick: tick <= 2), until_done=False, limit=3)
    stats = b.transfer_stats()
    assert stats["units_moved"] == pytest.approx(6.0)
    assert stats["partial_exchanges"] == 1 and stats["exchanges"] == 0
    assert stats["exchange_seconds"] == pytest.approx(2.0)
    # byte for byte: robot 0 alone holds 12 - 4 (cell 1, delivered) - 2 (half of cell 2)
    assert b.unique_data().tolist() == pytest.approx([6.0, 0.0])
    assert b.ledger.partial == {(2, int(b.ledger.bit(1))): pytest.approx(2.0)}
    assert b.robots[1].knowledge.known[1] and not b.robots[1].knowledge.known[2]
    assert b.robots[0].mode is Mode.EXPLORE
    # losing robot 0 now loses what only it held: 6 units, not 8 or 12
    b.lost(0)
    assert b.lost_unique_data() == pytest.approx(6.0)


def test_a_later_exchange_resumes_the_partial_cell():
    b = brain({1: 4, 2: 4, 3: 4})
    meet(b)
    run_ticks(b, Links(rate=3.0, up=lambda tick: tick <= 2), until_done=False, limit=3)
    meet(b)
    run_ticks(b, Links(rate=3.0))
    stats = b.transfer_stats()
    assert stats["units_moved"] == pytest.approx(12.0)  # 6 + the 6 still missing, not 8
    assert stats["exchange_seconds"] == pytest.approx(4.0)
    assert b.unique_data().tolist() == [0, 0] and not b.ledger.partial


def test_both_sides_send_in_turn():
    b = brain({1: 2, 2: 2})
    b.sense(1, np.array([10, 11], dtype=np.int64))  # robot 1 alone holds two 1-unit cells
    meet(b)
    # the order: cell 1 to robot 1, cell 10 to robot 0, cell 2 to robot 1, cell 11 to robot 0;
    # one tick at 3 units moves the first two: each side has got some of the other's data
    run_ticks(b, Links(rate=3.0, up=lambda tick: tick <= 1), until_done=False, limit=2)
    led = b.ledger
    assert b.transfer_stats()["units_moved"] == pytest.approx(3.0)
    assert int(led.holders[1]) & int(led.bit(1)) and int(led.holders[10]) & int(led.bit(0))
    assert not int(led.holders[2]) & int(led.bit(1)) and not led.partial
    assert b.unique_data().tolist() == [2, 1]


@pytest.mark.parametrize("gone", [1, 0])
def test_a_partner_lost_mid_exchange_ends_it_as_partial(gone):
    b = brain({1: 4, 2: 4})
    meet(b)
    links = Links(rate=1.0)
    run_ticks(b, links, until_done=False, limit=2)
    b.lost(gone)
    run_ticks(b, links, until_done=False, limit=1)
    assert b.transfer_stats()["partial_exchanges"] == 1
    kept = b.robots[1 - gone]
    assert b.robots[gone].mode is Mode.LOST  # the lost end stays lost, the other explores
    assert kept.mode is Mode.EXPLORE and kept.partner is None
    if gone == 1:
        assert b.unique_data()[0] == pytest.approx(8.0)  # robot 1's partial copy went with it


def test_timed_grid_runs_take_the_time_the_link_needs():
    small = {"map": "random", "size": (24, 24), "robots": 2}
    instant = run(Params(**small, radio="uhf"), 3)
    uhf = run(Params(**small, radio="uhf", exchange="timed"), 3)
    wifi = run(Params(**small, radio="wifi", exchange="timed"), 3)
    assert "transfers" not in instant and "exchange" not in instant["params"]
    for rec, rate in ((uhf, 256e3 / 8), (wifi, 6e6 / 8)):
        t = rec["transfers"]
        # a link at 2 cells and less: no packet lost, the whole rate
        assert t["exchange_seconds"] == pytest.approx(t["bytes_moved"] / rate, rel=1e-6)
    # the same data over a slower link: longer meetings, a longer run
    assert uhf["transfers"]["exchange_seconds"] > wifi["transfers"]["exchange_seconds"]
    assert uhf["steps"] > wifi["steps"] >= instant["steps"]
    assert run(Params(**small, radio="uhf", exchange="timed"), 3) == uhf


@pytest.mark.timeout(60)
def test_two_robots_sending_to_the_base_at_once_each_cell_arrives_once():
    # both robots hold cells the base lacks and reach it together: a cell the base got from
    # one of them is skipped in the other's queue (it once looped there for ever)
    rec = run(
        Params(
            map="random", size=(16, 16), strategy="base", robots=2, connection_time=60,
            radio="uhf", exchange="timed",
        ),
        1,
    )  # fmt: skip
    t = rec["transfers"]
    assert rec["completed"] and t["exchanges"] == rec["exchanges"] > 0
    # a unit moves only to a receiver that lacks it: each cell's data reaches at most the two
    # ends that did not gather it (the other robot, the base), never one twice
    assert 0 < t["units_moved"] <= 2 * rec["data_total"]
    assert t["bytes_moved"] == pytest.approx(t["units_moved"] * 100_000)


def test_two_timed_exchanges_with_the_base_at_once_both_end():
    # both robots hold cell 1 and exchange with the base in the same ticks: the cell reaches
    # the base through the first; the second has nothing left to send for it (it used to
    # spin on it for ever)
    b = brain({1: 4, 2: 4}, strategy="base")
    b.sense(1, np.array([1, 2], dtype=np.int64))
    links = Links(rate=2.0)
    links.cells[1] = START
    for k in (0, 1):
        b.robots[k].mode = Mode.TO_BASE
    ticks = 0
    while ticks < 50 and any(r.mode is not Mode.EXPLORE for r in b.robots):
        ticks += 1
        links.tick = ticks
        b.begin_tick(ticks)
        b.communicate(ticks, links)
    assert all(r.mode is Mode.EXPLORE for r in b.robots) and ticks < 50
    assert b.ledger.held_by(None) == 8  # the base has both cells, once each
    stats = b.transfer_stats()
    assert stats["exchanges"] == 2 and ticks == 3
    # each cell once at the base: a cell already there is skipped and the tick's budget goes
    # on to the next (robot 0's second tick sends half of cell 2 after skipping cell 1)
    assert stats["units_moved"] == 8.0 and stats["exchange_seconds"] == 4.0
