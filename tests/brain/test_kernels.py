"""The two kernel backends give identical results: same hits in the same order, same parents,
same tie-breaks, same visited cells. Run records must not depend on which one a body uses."""

import numpy as np
import pytest

from marsbullet.brain.kernels import load
from marsbullet.missions import exploration

COMPILED, VECTORISED = load("numba"), load("numpy")


def _maps(seed, count):
    """Random maps of every shape from 1 x 1 up, from empty to fully open, with targets."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        w, h = (int(v) for v in rng.integers(1, 28, size=2))
        n = w * h
        ok = rng.random(n) < rng.uniform(0.2, 1.0)
        targets = rng.random(n) < rng.uniform(0.0, 0.15)
        yield rng, w, h, ok, targets, int(rng.integers(n))


def _bfs(k, ok, targets, w, h, start, stop):
    n = w * h
    gen = np.full(n, 3, dtype=np.int64)  # stale stamps from an earlier search: must be ignored
    parent, dist = np.full(n, -7, dtype=np.int64), np.full(n, -7, dtype=np.int64)
    queue, hits = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    nhits = k.bfs(ok, targets, w, h, start, stop, gen, 4, parent, dist, queue, hits)
    seen = gen == 4
    return nhits, hits[:nhits].tolist(), seen.tolist(), parent[seen].tolist(), dist[seen].tolist()


@pytest.mark.parametrize("stop", [True, False])
def test_bfs_is_identical(stop):
    for _, w, h, ok, targets, start in _maps(1 + stop, 300):
        ref = _bfs(COMPILED, ok, targets, w, h, start, stop)
        assert _bfs(VECTORISED, ok, targets, w, h, start, stop) == ref
        # the start itself a target, and a start on a blocked cell
        t = targets.copy()
        t[start] = True
        assert _bfs(VECTORISED, ok, t, w, h, start, stop) == _bfs(
            COMPILED, ok, t, w, h, start, stop
        )
        o = ok.copy()
        o[start] = False
        assert _bfs(VECTORISED, o, targets, w, h, start, stop) == _bfs(
            COMPILED, o, targets, w, h, start, stop
        )


def test_meeting_bfs_frontier_and_backtrack_are_identical():
    for rng, w, h, ok, _, start in _maps(3, 300):
        n = w * h
        # few offers, integer-valued costs: ties between cells are common and must break alike
        offer = np.where(rng.random(n) < 0.1, rng.integers(0, 30, size=n), np.inf)
        assert VECTORISED.meeting_bfs(ok, offer, w, h, start) == COMPILED.meeting_bfs(
            ok, offer, w, h, start
        )
        known = rng.random(n) < 0.5
        safe = known & ok
        assert np.array_equal(
            VECTORISED.frontier(known, safe, w, h), COMPILED.frontier(known, safe, w, h)
        )
        parent = np.full(n, -1, dtype=np.int64)
        work = [np.zeros(n, dtype=np.int64) for _ in range(4)]
        none = np.zeros(n, dtype=bool)
        COMPILED.bfs(ok, none, w, h, start, False, work[0], 1, parent, *work[1:])
        goal = int(rng.integers(n))
        assert (
            VECTORISED.backtrack(parent, goal).tolist() == COMPILED.backtrack(parent, goal).tolist()
        )


def test_sensing_bookkeeping_is_identical():
    rng = np.random.default_rng(4)
    for _ in range(100):
        w, h = (int(v) for v in rng.integers(1, 30, size=2))
        n, robots = w * h, int(rng.integers(1, 16))
        r = rng.uniform(0.5, 6)
        dx, dy = np.meshgrid(np.arange(-6, 7), np.arange(-6, 7))
        disk = dx**2 + dy**2 <= r * r
        dx, dy = dx[disk].astype(np.int64), dy[disk].astype(np.int64)
        passable, accessible = rng.random(n) < 0.8, rng.random(n) < 0.9
        values = rng.integers(1, 5, size=n).astype(np.int64)
        state = {
            name: (np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, np.uint16), np.zeros(n, bool))
            for name in ("compiled", "vectorised")
        }
        for _ in range(20):
            cell, bot = int(rng.integers(n)), int(rng.integers(robots))
            cells = COMPILED.disk_cells(cell, w, h, dx, dy)
            assert VECTORISED.disk_cells(cell, w, h, dx, dy).tolist() == cells.tolist()
            out = {}
            to_base = rng.random() < 0.2  # an exchange with the base now and then
            for name, k in (("compiled", COMPILED), ("vectorised", VECTORISED)):
                known, safe, holders, seen = state[name]
                if to_base:
                    holders[holders != 0] |= np.uint16(1 << 15)
                bit = np.uint16(1 << bot)
                got = k.observe(
                    cells, passable, known, safe, holders, bit, values, seen, accessible
                )
                unique, base = k.unique_data(holders, values, robots, np.uint16(1 << 15))
                out[name] = (got, unique.tolist(), int(base))
            assert out["vectorised"] == out["compiled"]
            for a, b in zip(state["compiled"], state["vectorised"], strict=True):
                assert np.array_equal(a, b)


@pytest.mark.parametrize("strategy", ["rendezvous", "base"])
def test_a_whole_run_is_identical_on_either_backend(monkeypatch, strategy):
    # the grid body on the numpy kernels (the physics body's): every plan, tie and data count
    params = exploration.Params(map="random", size=(28, 22), robots=3, strategy=strategy)
    ref = exploration.run(params, 5)
    monkeypatch.setitem(exploration.KERNELS, "grid", "numpy")
    got = exploration.run(params, 5)
    ref.pop("timing", None)
    got.pop("timing", None)
    assert got == ref


def test_unknown_backend_is_refused():
    with pytest.raises(ValueError, match="unknown kernel backend"):
        load("fortran")  # type: ignore[arg-type]


def _spread(k, ok, targets, w, h, start, n, spread, reach):
    size = w * h
    gen = np.full(size, 3, dtype=np.int64)
    dist, queue = np.full(size, -7, dtype=np.int64), np.empty(size, dtype=np.int64)
    out = np.full((n, 2), -9, dtype=np.int64)
    got = k.spread_targets(ok, targets, w, h, start, n, spread, reach, gen, 4, dist, queue, out)
    seen = gen == 4
    return got, out[:got].tolist(), seen.tolist(), dist[seen].tolist()


def test_spread_targets_and_local_view_are_identical():
    for rng, w, h, ok, targets, start in _maps(7, 200):
        for n, spread, reach in ((4, 4, 14), (2, 1, 0), (6, 3, 5)):
            ref = _spread(COMPILED, ok, targets, w, h, start, n, spread, reach)
            assert _spread(VECTORISED, ok, targets, w, h, start, n, spread, reach) == ref
        holders = rng.integers(0, 8, size=w * h).astype(np.int64)
        values = rng.integers(0, 5, size=w * h).astype(np.float64)
        x, y, r = int(rng.integers(-2, w + 2)), int(rng.integers(-2, h + 2)), 3
        views = []
        for k in (COMPILED, VECTORISED):
            out = np.full((4, 2 * r + 1, 2 * r + 1), 0.5)
            k.local_view(targets, ok, holders, values, 2, w, h, x, y, r, out)
            views.append(out)
        np.testing.assert_array_equal(views[1], views[0])
