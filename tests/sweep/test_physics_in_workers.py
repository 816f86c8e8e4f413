"""PyBullet runs through the sweep machinery: one client per run, created in the worker."""

from marsbullet.sweep import RunSpec, map_runs


def _strip(rec):
    return {k: v for k, v in rec.items() if k != "timing"}


def test_physics_runs_in_spawned_workers_match_in_process_runs():
    specs = [
        RunSpec("drive", {"map": "rugged", "starts": [[50, 50]], "waypoints": [[53, 51]]}, s)
        for s in range(4)
    ]
    here = map_runs(specs, workers=1, progress=False)
    there = map_runs(specs, workers=2, progress=False, max_tasks_per_child=2)
    assert [_strip(r) for r in here] == [_strip(r) for r in there]
    assert all(r["rovers"][0]["status"] == "arrived" for r in here)
