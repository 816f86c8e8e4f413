import numpy as np

from marsbullet.brain.exploration.knowledge import DataLedger, Knowledge


def test_unique_data_counts_exactly():
    values = np.array([1, 2, 3, 4, 1, 2])
    led = DataLedger(values, n_robots=3)
    assert led.record(0, np.array([0, 1, 2])) == 6
    assert led.record(1, np.array([2, 3])) == 7
    # robot 0 alone holds cells 0, 1; robot 1 alone holds cell 3; cell 2 is shared
    assert led.unique_per_robot().tolist() == [3, 4, 0]
    led.exchange(0, 1)
    assert led.unique_per_robot().tolist() == [0, 0, 0]
    assert led.held_by(0) == led.held_by(1) == 10
    led.record(2, np.array([5]))
    led.exchange(2, None)  # to the base: no longer at risk
    assert led.unique_per_robot().tolist() == [0, 0, 0]
    assert led.held_by(None) == 2


def test_knowledge_learn_and_merge():
    truth = np.array([True, False, True, True])
    a, b = Knowledge(4), Knowledge(4)
    assert a.learn(np.array([0, 1]), truth).tolist() == [0, 1]
    assert a.learn(np.array([1, 2]), truth).tolist() == [2]  # only new cells count
    assert a.safe.tolist() == [True, False, True, False]
    b.learn(np.array([3]), truth)
    a.merge(b)
    assert a.known.tolist() == [True, True, True, True]
    assert a.safe.tolist() == [True, False, True, True]
