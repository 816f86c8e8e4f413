"""The relay strategy: it passes the conformance kit, relays ferry the explorers' data to the
base and never explore, their posts move out with the explorers, and its options are checked."""

from __future__ import annotations

import pytest

from marsbullet.brain.events import BASE
from marsbullet.episode import Hook
from marsbullet.missions import exploration
from marsbullet.missions.conformance import check_strategy


class _Keep(Hook):
    def on_end(self, episode, outcome):
        self.brain = episode.brain


def test_relay_passes_the_kit_on_the_grid():
    records = check_strategy("relay", robots=(1, 2, 3, 5))
    assert all(r["completed"] for r in records)
    check_strategy("relay", {"relays": 2, "reach": 0.8}, robots=(4,), seeds=(0,))
    check_strategy("relay", robots=(3,), seeds=(0,), radio="uhf", exchange="timed")
    check_strategy("relay", robots=(3,), seeds=(0,), faults=["lose:2@100"])  # the relay lost


@pytest.mark.slow
def test_relay_passes_the_kit_on_physics():
    check_strategy("relay", bodies=("physics",), robots=(3,), seeds=(0,))


def test_relays_ferry_data_to_the_base_and_never_explore():
    keep = _Keep()
    params = exploration.Params(map="rugged", strategy="relay", robots=3, connection_time=100.0)
    record = exploration.run(params, 0, hooks=[keep])
    brain = keep.brain
    relay = 2
    assert brain.strategy.relays == [relay]
    events = record["events"]
    handed = [e for e in events if e["kind"] == "exchange" and e.get("partner") == relay]
    ferried = [
        e
        for e in events
        if e["kind"] == "exchange" and e["robot"] == relay and e.get("partner") == BASE
    ]
    assert handed and ferried  # explorers hand data to the relay, the relay takes it home
    assert brain.robots[relay].trips == 0  # it never planned an exploration trip
    assert brain.strategy.post[relay] != brain.start  # its post moved out with the explorers
    assert record["completed"]


def test_one_robot_has_no_relay_and_uses_the_base():
    keep = _Keep()
    params = exploration.Params(map="random", size=(24, 24), strategy="relay", robots=1)
    record = exploration.run(params, 0, hooks=[keep])
    assert keep.brain.strategy.relays == [] and record["completed"]


@pytest.mark.parametrize(
    "options, says",
    [
        ({"relays": 0}, "relays"),
        ({"reach": 0}, "reach"),
        ({"reach": 1.5}, "reach"),
        ({"hops": 2}, "hops"),
    ],
)
def test_relay_options_are_checked(options, says):
    with pytest.raises(ValueError, match=says):
        exploration.Params(strategy="relay", strategy_options=options)


def test_relay_options_are_in_the_record_and_the_key():
    dumped = exploration.Params(strategy="relay").model_dump(mode="json")
    assert dumped["strategy_options"] == {"relays": 1, "reach": 0.5}


def test_the_committed_block_is_the_committed_csvs_table():
    from marsbullet.core.docblocks import block
    from tests.report.experiment_scripts import ROOT, load

    script = load("experiments/exploration/relay.py")
    rows = script.read_rows(script.OUT / "relay.csv")
    assert len(rows) == 2 * 2 * 4 * 3 and all(int(r["runs"]) == 20 for r in rows)
    page = (ROOT / "docs" / "strategies.md").read_text(encoding="utf-8")
    assert block(page, script.DOCS_WHO) == script.docs_table(rows).strip("\n")
