"""The sweep report tabulates why physics rovers were lost."""

from __future__ import annotations

from marsbullet.report.sweep import lost_rover_tables


def _commit(robots, losses, status="ok"):
    record = {"lost_rovers": losses}
    return {"command": "explore", "status": status, "params": {"robots": robots}, "record": record}


def test_losses_are_counted_per_configuration_cause_manoeuvre_and_hazard():
    tipped = {"cause": "tipped", "manoeuvre": "recovering", "hazard": 4}
    fell = {"cause": "fell_through_terrain", "manoeuvre": "driving", "hazard": 1}
    commits = [_commit(3, [tipped, fell]), _commit(3, [tipped]), _commit(5, [])]
    per_config, detail = lost_rover_tables(commits, ["param.robots"])
    rows = {(r.robots, r.cause): r.rovers for r in per_config.itertuples()}
    assert rows == {("3", "tipped"): 2, ("3", "fell_through_terrain"): 1}
    got = {(r.cause, r.manoeuvre, r.hazard): r.rovers for r in detail.itertuples()}
    assert got == {("tipped", "recovering", 4): 2, ("fell_through_terrain", "driving", 1): 1}


def test_no_losses_say_so_and_grid_runs_give_no_table():
    per_config, detail = lost_rover_tables([_commit(2, [])], ["param.robots"])
    assert per_config.to_dict("records") == [{"runs": 1, "rovers lost": 0}] and detail is None
    grid = {"command": "explore", "status": "ok", "params": {"robots": 2}, "record": {}}
    assert lost_rover_tables([grid], ["param.robots"]) is None
