import numpy as np
import pytest

from marsbullet.brain.exploration.knowledge import DataLedger, MapKnowledge
from marsbullet.brain.kernels import BACKENDS, load


@pytest.fixture(params=BACKENDS)
def kernels(request):
    """Every ledger test runs on both kernel backends."""
    return request.param


class Team:
    """A ledger, one knowledge map per robot and the team's coverage, as the brain holds them."""

    def __init__(self, values, n_robots, kernels, passable=None):
        n = len(values)
        self._observe = load(kernels).observe
        self.ledger = DataLedger(np.asarray(values), n_robots, kernels)
        self.maps = [MapKnowledge(n) for _ in range(n_robots)]
        self.passable = np.ones(n, bool) if passable is None else np.asarray(passable)
        self.seen = np.zeros(n, bool)
        self.accessible = np.ones(n, bool)

    def see(self, robot, cells):
        k = self.maps[robot]
        return self._observe(
            np.asarray(cells, dtype=np.int64),
            self.passable,
            k.known,
            k.safe,
            self.ledger.holders,
            self.ledger.bit(robot),
            self.ledger.values,
            self.seen,
            self.accessible,
        )


def test_unique_data_counts_exactly(kernels):
    team = Team([1, 2, 3, 4, 1, 2], 3, kernels)
    led = team.ledger
    assert team.see(0, [0, 1, 2]) == (6, 3)
    assert team.see(1, [2, 3]) == (7, 1)  # cell 2 is new to robot 1, not to the team
    assert team.see(1, [3]) == (0, 0)  # seeing a known cell again gains nothing
    # robot 0 alone holds cells 0, 1; robot 1 alone holds cell 3; cell 2 is shared
    assert led.unique_per_robot().tolist() == [3, 4, 0]
    led.exchange(0, 1)
    assert led.unique_per_robot().tolist() == [0, 0, 0]
    assert led.held_by(0) == led.held_by(1) == 10
    team.see(2, [5])
    assert led.unique_per_robot().tolist() == [0, 0, 2]
    led.exchange(2, None)  # to the base: no longer at risk
    assert led.unique_per_robot().tolist() == [0, 0, 0]
    assert led.held_by(None) == 2


def test_knowledge_learn_and_merge(kernels):
    team = Team([1, 1, 1, 1], 2, kernels, passable=[True, False, True, True])
    a, b = team.maps
    team.see(0, [0, 1])
    team.see(0, [1, 2])
    assert a.known.tolist() == [True, True, True, False]
    assert a.safe.tolist() == [True, False, True, False]  # the hazard is learnt with the cell
    team.see(1, [3])
    a.merge(b)
    assert a.known.tolist() == [True, True, True, True]
    assert a.safe.tolist() == [True, False, True, True]
