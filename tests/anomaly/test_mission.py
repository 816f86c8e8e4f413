import json
import math

import numpy as np
import pytest

from marsbullet.cli.main import main
from marsbullet.core.errors import InputError
from marsbullet.missions.anomaly import Params, run, start_cells
from marsbullet.runs import get_command

CMD = get_command("anomaly")


def _run(seed=0, **kw):
    return CMD.run(kw, seed)


def test_same_seed_same_json_different_seed_different():
    kw = dict(robots=3, steps=25, mill_sigma=5.0, mill_offset=30.0)
    a = json.dumps(_run(4, **kw), sort_keys=True)
    assert a == json.dumps(_run(4, **kw), sort_keys=True)
    b = json.dumps(_run(5, **kw), sort_keys=True)
    assert a != b


def test_record_shape_and_inputs_echoed():
    r = _run(1, robots=2, steps=30, share=False)
    for key in ("distance_error", "strength_error", "team_distance_error"):
        assert len(r[key]) == 30
    assert r["final_distance_error"] == r["distance_error"][-1]
    assert r["final_strength_error"] == r["strength_error"][-1]
    assert r["params"]["robots"] == 2 and r["params"]["share"] is False and r["seed"] == 1
    assert len(r["tracks"]) == 2 and len(r["tracks"][0]) == 31
    # The team prediction is the robots' mean prediction and is what team_distance_error scores.
    k = 20
    robots = np.array([r["predictions"][i][k] for i in range(2)], float)
    np.testing.assert_allclose(r["team_predictions"][k], robots.mean(axis=0), atol=1e-5)
    dv = r["devils"][0]
    tp = r["team_predictions"][k]
    assert r["team_distance_error"][k] == pytest.approx(
        math.hypot(tp[0] - dv["x"], tp[1] - dv["y"]), abs=1e-4
    )
    # One cell per step, 8-connected, on the map.
    steps = np.diff(np.array(r["tracks"][0]), axis=0)
    assert np.abs(steps).max() == 1 and (np.abs(steps).sum(axis=1) > 0).all()
    json.dumps(r, allow_nan=False)


def test_start_cells_are_fixed_equidistant_and_depend_on_count():
    for n in (1, 2, 5):
        cells = np.array(start_cells(n, 100, 100, 0.3), float)
        r = np.hypot(*(cells - 50).T)
        assert np.all(np.abs(r - 30) < 1.5)
        if n > 1:
            gaps = np.hypot(*(cells - np.roll(cells, 1, axis=0)).T)
            assert gaps.max() - gaps.min() < 1.5
    assert start_cells(2, 100, 100, 0.3) == [(50, 80), (50, 20)]


def test_paper_regime_errors_shrink_as_robots_close_in():
    # Median over a few seeds: the 1/32-reach regime (S = 25 kV·m, factor 5) starts tens of
    # metres off and ends within a couple of metres once the robots reach the devil.
    runs = [_run(s, robots=2, share=True, record_tracks=False) for s in range(4)]
    d = np.array([r["distance_error"] for r in runs], float)
    assert np.median(d[:, 0]) > 10
    assert np.median(d[:, -1]) < 2


def test_matched_regime_finds_source_immediately():
    # S = 25 with factor 5: every noise-free line ends on the source (docs/anomaly.md).
    r = _run(2, robots=2, strength=25.0, steps=15, record_tracks=False)
    d = np.array(r["distance_error"][3:])
    assert np.median(d) < 1.0 and np.mean(d < 2.0) > 0.7
    slow = _run(2, robots=2, steps=15, record_tracks=False)  # S = 25 kV·m: lines reach 1/32
    assert np.median(slow["distance_error"][3:]) > 10


def test_nearest_devil_metric_and_explicit_devils():
    r = _run(
        0,
        robots=1,
        steps=6,
        devil_list=[{"x": 50.5, "y": 85.5}, {"x": 10.0, "y": 10.0, "strength": 1e5}],
        estimator="nls",
    )
    start = np.array(r["tracks"][0][0]) + 0.5
    assert math.hypot(*(start - (50.5, 85.5))) < 6
    # Scored against the nearer devil (and its strength), not the stronger far one.
    p = r["predictions"][0][-1]
    assert r["distance_error"][-1] == pytest.approx(math.hypot(p[0] - 50.5, p[1] - 85.5), abs=1e-5)
    assert r["strength_error"][-1] == pytest.approx(abs(p[2] - 25_000.0), rel=1e-5, abs=1e-3)


def test_moving_devil_and_lifetime():
    r = _run(3, robots=2, steps=10, moving=1.0, step_seconds=2.0)
    d = r["devils"][0]
    assert math.hypot(d["vx"], d["vy"]) == pytest.approx(1.0, abs=1e-5)
    gone = _run(3, robots=2, steps=10, lifetime=7.0, step_seconds=2.0)
    # Alive at t = 2, 4, 6 s (steps 0-2); no devil to score against afterwards.
    assert all(v is not None for v in gone["distance_error"][:3])
    assert all(v is None for v in gone["distance_error"][3:])


def test_physical_field_strength_only_compared_in_matching_units():
    eg = _run(0, robots=2, steps=5, field="physical", record_tracks=False)
    assert eg["strength_units"] == "V/m" and not eg["strength_comparable"]
    assert all(v is None for v in eg["strength_error"])
    nls = _run(0, robots=2, steps=5, field="physical", estimator="nls", record_tracks=False)
    assert nls["strength_comparable"]


@pytest.mark.parametrize(
    "bad, field",
    [
        ({"robots": 0}, "robots"),
        ({"estimator": "kalman"}, "estimator"),
        ({"field": "magnetic"}, "field"),
        ({"devil_list": [{"x": 20.0, "y": 101.0}]}, "devil_list.0.y"),
        ({"robtos": 2}, "robtos"),
    ],
)
def test_bad_input_names_the_field(bad, field):
    with pytest.raises(InputError) as info:
        _run(0, **bad)
    assert info.value.field == field


def test_cli_json_and_exit_status(capsys):
    assert main(["anomaly", "--robots", "2", "--no-share", "--steps", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["distance_error"]) == 5 and out["params"]["share"] is False
    assert main(["anomaly", "--robots", "0"]) == 2
    assert "robots" in capsys.readouterr().err
    assert main(["anomaly", "--estimator", "kalman"]) == 2
    assert main(["anomaly", "--devil-at", "-3", "40"]) == 2
    assert "--devil-at: [0].x" in capsys.readouterr().err


def test_params_defaults_are_the_documented_reproduction():
    p = Params()
    assert (p.scaling_factor, p.top_n, p.n_recent, p.trim, p.p_random, p.deviation_deg) == (
        5.0,
        5,
        20,
        0.2,
        0.2,
        45.0,
    )
    assert run(p, 0)["strength_units"] == "V*m"
