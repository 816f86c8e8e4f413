"""PyBullet runs through the sweep machinery: one client per run, created in the worker."""

from marsbullet.sweep import RunSpec, map_runs


def _strip(rec):
    return {k: v for k, v in rec.items() if k != "timing"}


def test_physics_runs_in_spawned_workers_match_in_process_runs(capfd):
    specs = [
        RunSpec("drive", {"map": "rugged", "starts": [[50, 50]], "waypoints": [[53, 51]]}, s)
        for s in range(4)
    ]
    here = map_runs(specs, workers=1, progress=False)
    capfd.readouterr()
    there = map_runs(specs, workers=2, progress=False, max_tasks_per_child=2)
    out, err = capfd.readouterr()
    # PyBullet's banner and "argv[0]=" stay off the sweep's terminal (once per run, they broke
    # the progress bar); this process's own world still prints them, to stderr
    assert "argv[0]" not in out + err and "pybullet build time" not in out + err
    assert [_strip(r) for r in here] == [_strip(r) for r in there]
    assert all(r["rovers"][0]["status"] == "arrived" for r in here)
