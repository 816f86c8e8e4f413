"""The physics runs that once stalled now complete (slow: real PyBullet runs, ~1 min each).

Each row is a run of the stall check (experiments/sweeps/physics_stall_check.toml) that ended
``stalled`` before a fix: rovers learnt as terrain (rendezvous, 3 rovers), rovers pushing
against each other (base, 4 rovers), rovers giving way to each other for ever (base, 2 and 4).
"""

from __future__ import annotations

import pytest

from marsbullet.runs import run_by_name

STALLED_BEFORE = [
    ({"strategy": "rendezvous", "robots": 3}, 0),
    ({"strategy": "base", "robots": 4}, 1),
    ({"strategy": "base", "robots": 2}, 1),
    ({"strategy": "base", "robots": 2}, 2),
]


@pytest.mark.slow
@pytest.mark.parametrize("params, seed", STALLED_BEFORE)
def test_once_stalled_physics_run_completes(params, seed):
    rec = run_by_name(
        "explore",
        {
            "map": "random",
            "size": [24, 24],
            "body": "physics",
            "connection_time": 100.0,
            **params,
        },
        seed,
    )
    assert rec["termination"] == "completed", rec.get("stall_reason")
    assert rec["cells_seen"] >= rec["accessible_cells"] - rec["unreachable_cells"]
