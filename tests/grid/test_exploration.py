"""Whole exploration runs on the grid body: protocols, termination, determinism, paper trends."""

import json
import math

import numpy as np
import pytest

from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Mode
from marsbullet.cli.main import main
from marsbullet.missions.exploration import Params, run


def run_with(**kw):
    return run(Params(**kw), kw.pop("seed", 0) if "seed" in kw else 0)


@pytest.fixture
def corridor(tmp_path):
    hazard = np.full((5, 41), 5, dtype=np.uint8)
    hazard[2, :] = 1  # one-cell-wide corridor along y = 2 through the centre (20, 2)
    path = tmp_path / "corridor.npy"
    np.save(path, hazard)
    return str(path)


def test_rendezvous_meeting_point_on_a_corridor():
    # Two robots at the ends of a known corridor meet half-way, on cells both know.
    passable = np.zeros((1, 21), dtype=bool)
    passable[0, :] = True
    cfg = ExplorationConfig(strategy="rendezvous", connection_time=1)
    rngs = [np.random.default_rng(k) for k in range(2)]
    brain = ExplorationBrain(passable, np.ones(21), 2, 10, cfg, np.ones(21), rngs)
    for r in brain.robots:
        brain.sense(r.rid, np.arange(21))

    class Links:
        def __init__(self):
            self.cells = [0, 20]

        def position(self, k):
            return self.cells[k]

        def long_link(self, a, b):
            return True

        def short_link(self, a, b):
            return abs(self.cells[a] - self.cells[b]) <= 1

    links = Links()
    brain.robots[0].new_data = 5
    brain.communicate(1, links)
    a, b = brain.robots
    assert a.mode is Mode.TO_MEETING and b.mode is Mode.TO_MEETING
    assert a.meeting_cell == b.meeting_cell == 10
    assert list(a.path)[-1] == 10 and list(b.path)[-1] == 10
    links.cells = [9, 10]
    brain.communicate(2, links)
    assert a.mode is Mode.EXPLORE and brain.counters.exchanges == 1


def test_busy_partner_declines_and_requester_retries():
    passable = np.ones((1, 9), dtype=bool)
    cfg = ExplorationConfig(strategy="rendezvous", connection_time=1, retry_interval=7)
    rngs = [np.random.default_rng(k) for k in range(3)]
    brain = ExplorationBrain(passable, np.ones(9), 3, 4, cfg, np.ones(9), rngs)
    for r in brain.robots:
        brain.sense(r.rid, np.arange(9))

    class Links:
        def position(self, k):
            return [0, 8, 4][k]

        def long_link(self, a, b):
            return True

        def short_link(self, a, b):
            return False

    brain.robots[0].new_data = brain.robots[1].new_data = 5
    brain.robots[2].mode = Mode.TO_BASE  # committed elsewhere: must decline
    brain.communicate(3, Links())
    assert brain.robots[0].partner == 1 and brain.robots[1].partner == 0
    assert brain.counters.declined_busy >= 1
    brain.robots[2].mode = Mode.EXPLORE
    brain.robots[2].new_data = 5
    brain.communicate(4, Links())  # robot 2 asks; both others are busy -> retry later
    assert brain.robots[2].mode is Mode.EXPLORE
    assert brain.robots[2].retry_at == 4 + 7


def test_corridor_run_completes_with_exchanges(corridor):
    rec = run_with(map=corridor, strategy="rendezvous", robots=2, connection_time=5)
    assert rec["completed"] and rec["accessible_cells"] == 41
    assert rec["exchanges"] >= 1
    base = run_with(map=corridor, strategy="base", robots=2, connection_time=5)
    assert base["completed"] and base["exchanges"] >= 1


def test_unreachable_pocket_does_not_hang(tmp_path):
    hazard = np.ones((15, 15), dtype=np.uint8)
    hazard[1:6, 1:6] = 5
    hazard[3, 3] = 1  # a passable cell walled in: never reachable
    path = tmp_path / "pocket.npy"
    np.save(path, hazard)
    rec = run_with(map=str(path), strategy="base", robots=3, connection_time=10)
    assert rec["completed"]
    assert rec["accessible_cells"] == 15 * 15 - 25


@pytest.mark.parametrize("robots", [1, 10])
def test_one_to_ten_robots(robots):
    rec = run_with(map="random", size=(30, 30), strategy="rendezvous", robots=robots)
    assert rec["completed"]


def _cli_json(capsys, *args):
    assert main(["explore", "--json", *args]) == 0
    return capsys.readouterr().out


def test_same_seed_same_json_different_seed_different_map(capsys):
    a = _cli_json(capsys, "--map", "random", "--size", "40x30", "--seed", "4", "--robots", "3")
    b = _cli_json(capsys, "--map", "random", "--size", "40x30", "--seed", "4", "--robots", "3")
    c = _cli_json(capsys, "--map", "random", "--size", "40x30", "--seed", "5", "--robots", "3")
    assert a == b
    ja, jc = json.loads(a), json.loads(c)
    assert ja["accessible_cells"] != jc["accessible_cells"] or ja["steps"] != jc["steps"]
    for key in (
        "steps",
        "moves",
        "cells_seen",
        "accessible_cells",
        "movement_per_cell",
        "mean_unique_data",
        "completed",
        "params",
    ):
        assert key in ja
    assert ja["command"] == "explore" and ja["seed"] == 4 and ja["params"]["robots"] == 3


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--map", "mountains"], "--map"),
        (["--robots", "0"], "--robots"),
        (["--connection-time", "-5"], "--connection-time"),
        (["--strategy", "relais"], "--strategy"),
    ],
)
def test_bad_input_exits_2_naming_the_field(capsys, args, flag):
    assert main(["explore", *args]) == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_malformed_map_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "broken.npy"
    bad.write_bytes(b"\x93NUMPY garbage")
    assert main(["explore", "--map", str(bad)]) == 2
    assert "--map" in capsys.readouterr().err


def test_paper_trends_on_a_reduced_sweep():
    """Rendezvous explores with fewer moves per cell, finishes sooner and keeps less unique
    data at risk than the base station; more robots lower moves per cell seen (Table I)."""

    records = {
        (s, n): [run(Params(map="rugged", strategy=s, robots=n), seed) for seed in range(2)]
        for s in ("base", "rendezvous")
        for n in (1, 2, 4)
    }

    def mean(strategy, robots, key):
        vals = [r[key] for r in records[(strategy, robots)]]
        return float(np.mean([np.mean(v) if isinstance(v, list) else v for v in vals]))

    for n in (2, 4):
        assert mean("rendezvous", n, "movement_per_cell") < mean("base", n, "movement_per_cell")
        assert mean("rendezvous", n, "steps") < mean("base", n, "steps")
        assert mean("rendezvous", n, "mean_unique_data") < mean("base", n, "mean_unique_data")
    assert mean("base", 4, "movement_per_cell") < mean("base", 2, "movement_per_cell")
    assert mean("rendezvous", 4, "movement_per_cell") < mean("rendezvous", 1, "movement_per_cell")


def test_time_series_are_sampled_every_record_every_ticks():
    rec = run_with(map="random", size=(30, 30), strategy="base", robots=2, record_every=7)
    n = len(rec["mean_unique_data"])
    assert n == -(-rec["steps"] // 7) + 1  # ticks 0, 7, 14, ... before the end, plus the end
    assert len(rec["base_data"]) == n
    assert rec["base_data"][0] == 0 and rec["base_data"][-1] > 0  # transfers reached the base
    assert rec["base_data"] == sorted(rec["base_data"])  # the base never loses data


def test_a_mission_that_cannot_go_on_stops_as_stalled():
    # one robot that never enters a cell: stalled after stall_ticks; lost: stalled at once
    passable = np.ones((9, 9), dtype=bool)
    cfg = ExplorationConfig(strategy="base", stall_ticks=20)
    brain = ExplorationBrain(
        passable, np.ones(81), 1, 40, cfg, np.ones(81), [np.random.default_rng(0)]
    )
    brain.sense(0, np.array([40]))

    class Links:
        def position(self, k):
            return 40

        def short_link(self, a, b):
            return True

        def long_link(self, a, b):
            return True

    for tick in range(1, 21):
        brain.communicate(tick, Links())
        assert not brain.stalled
    brain.communicate(21, Links())
    assert brain.stalled and not brain.done
    assert "no robot moved" in brain.stall_reason()

    lone = ExplorationBrain(
        passable, np.ones(81), 1, 40, cfg, np.ones(81), [np.random.default_rng(0)]
    )
    lone.sense(0, np.array([40]))
    lone.lost(0)  # as a tipped rover is: nobody is left
    assert lone.stalled and lone.stall_reason() == "every robot lost"


def test_entering_a_later_path_cell_drops_the_skipped_ones():
    # a rover cutting a corner (physics body) may cross into path[1] without touching path[0]
    passable = np.ones((1, 9), dtype=bool)
    brain = ExplorationBrain(
        passable, np.ones(9), 1, 0, ExplorationConfig(), np.ones(9), [np.random.default_rng(0)]
    )
    brain.robots[0].path.extend([1, 2, 3, 4])
    brain.entered(0, 2, np.array([2]))
    assert list(brain.robots[0].path) == [3, 4]
    brain.entered(0, 7, np.array([7]))  # off the plan: the plan is kept
    assert list(brain.robots[0].path) == [3, 4] and brain.robots[0].moves == 2


def test_the_grid_body_measures_its_path_with_diagonals_sqrt2_long():
    from marsbullet.bodies.grid.exploration import GridExplorationBody

    w = 10
    body = GridExplorationBody(
        (10, w), 1, start=0, sensing_radius=1, short_range=2, long_range=None
    )
    body.move(0, 1)  # east: 1 cell
    body.move(0, 1 + w + 1)  # north-east: sqrt 2
    body.move(0, 2 + w)  # staying put costs nothing
    assert body.path_length[0] == pytest.approx(1.0 + math.sqrt(2.0))


def test_a_grid_record_carries_its_path_length_between_its_moves_and_sqrt2_times_them():
    from marsbullet.missions import exploration as E

    rec = E.run(E.Params(map="random", size=(24, 24), robots=2, connection_time=50), 3)
    assert rec["moves"] < rec["path_length_cells"] < math.sqrt(2.0) * rec["moves"]
