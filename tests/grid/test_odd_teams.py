"""The odd-team measurement of docs/exploration.md: its committed block is the committed CSV's
table, and its state hook splits a run's unique data exactly."""

import numpy as np

from marsbullet.core.docblocks import block
from marsbullet.missions.exploration import Params, run
from tests.report.experiment_scripts import ROOT, load


def test_the_committed_block_is_the_committed_csvs_table():
    script = load("experiments/exploration/odd_teams.py")
    rows = script.read_rows(script.OUT / "odd_teams.csv")
    page = (ROOT / "docs" / "exploration.md").read_text(encoding="utf-8")
    assert block(page, script.DOCS_WHO) == script.docs_table(rows).strip("\n")


def test_only_odd_teams_have_requests_turned_down_in_the_committed_data():
    script = load("experiments/exploration/odd_teams.py")
    rows = [
        r for r in script.read_rows(script.OUT / "odd_teams.csv") if r["strategy"] == "rendezvous"
    ]
    for r in rows:
        down = float(r["requests_turned_down"])
        assert (down > 0) == (int(r["robots"]) % 2 == 1), r


def test_the_state_hook_sees_a_turned_down_robot_in_a_three_robot_team():
    script = load("experiments/exploration/odd_teams.py")
    hook = script.StateHook()
    rec = run(Params(map="rugged", strategy="rendezvous", robots=3, connection_time=100), 0, [hook])
    states = np.array(hook.state)
    unique = np.array(hook.unique)
    assert (states == 1).any() and (states == 2).any()
    # every tick's unique data is split among the three states, none lost
    parts = sum(unique[states == k].sum() for k in range(3))
    assert parts == unique.sum()
    assert rec["requests"] > rec["exchanges"]  # some requests found no free partner
