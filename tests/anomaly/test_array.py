"""The array strategy: formations, parking and listening on the grid body, the pass record."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from marsbullet.bodies.grid.anomaly import GridAnomalyBody
from marsbullet.brain.anomaly.array import formation_posts
from marsbullet.core.errors import InputError
from marsbullet.fields import FieldMill, make_field
from marsbullet.missions.anomaly import ARRAY_PARAMS, Params
from marsbullet.runs import get_command

CMD = get_command("anomaly")


def test_formations():
    line = formation_posts("line", 5, (100.0, 100.0), 25.0, wind_deg=0.0)
    np.testing.assert_allclose(line[:, 0], 100.0)  # across a wind blowing along +x
    np.testing.assert_allclose(np.diff(line[:, 1]), 25.0)
    turned = formation_posts("line", 3, (0.0, 0.0), 10.0, wind_deg=90.0)
    np.testing.assert_allclose(turned, [[10.0, 0], [0, 0], [-10, 0]], atol=1e-12)
    grid = formation_posts("grid", 5, (0.0, 0.0), 30.0)
    np.testing.assert_allclose(
        sorted(map(tuple, grid)), sorted([(-30, -30), (30, -30), (30, 30), (-30, 30), (0, 0)])
    )
    tri = formation_posts("triangle", 5, (0.0, 0.0), 20.0)
    d = np.hypot(*(tri[:3, None] - tri[None, :3]).transpose(2, 0, 1))
    np.testing.assert_allclose(d[np.triu_indices(3, 1)], 40.0)  # equilateral, side 2 x spacing
    with pytest.raises(ValueError):
        formation_posts("circle", 5, (0.0, 0.0), 10.0)


def test_a_parked_robot_listens_at_the_mill_rate():
    field = make_field("physical", [])
    rng = [np.random.default_rng(i) for i in range(2)]
    mills = [FieldMill(7.0, 3.0), FieldMill(7.0, -3.0)]
    body = GridAnomalyBody(
        50, 50, [(10, 10), (20, 20)], field, mills, rng, step_seconds=5.0, listen_rate=20.0
    )
    body.command(0, (0, 0))
    body.command(1, (1, 0))
    assert body.advance() == 5.0
    parked, moving = body.readings(0), body.readings(1)
    assert len(parked) == 100 and len(moving) == 1
    times = np.array([r.t for r in parked])
    np.testing.assert_allclose(times, 0.05 * np.arange(1, 101))
    assert np.std([r.value for r in parked]) == pytest.approx(7.0, rel=0.2)
    assert moving[0].t == 5.0 and (moving[0].x, moving[0].y) == (21.5, 20.5)


def passing_run(speed=20.0, formation="line", seed=0, extra_steps=0, **kw):
    """A devil passing 15 m from the array's centre (1000, 1000) at t = 300 s, heading 20 deg
    (the run lasts until it is 800 m past, and ``extra_steps`` more)."""
    a = math.radians(20.0)
    u = np.array([math.cos(a), math.sin(a)])
    p_ca = np.array([1000.0, 1000.0]) + 15.0 * np.array([-u[1], u[0]])
    t_ca, lead = 300.0, 800.0 / speed  # born 800 m away, below the mills' noise
    x0 = p_ca - u * speed * lead
    params = dict(
        strategy="array",
        estimator="passes",
        formation=formation,
        field="physical",
        mill_sigma=7.0,
        mill_offset=30.0,
        robots=5,
        width=2000,
        height=2000,
        start_radius=0.01,
        steps=int((t_ca + lead) / 5.0) + extra_steps,
        devil_list=[dict(x=x0[0], y=x0[1], vx=speed * u[0], vy=speed * u[1], t_start=t_ca - lead)],
        **{"record_tracks": False, **kw},
    )
    return CMD.run(params, seed)


def test_the_array_parks_listens_and_finds_the_track():
    r = passing_run()
    assert r["posts"] == [[1000.0, y] for y in (950.0, 975.0, 1000.0, 1025.0, 1050.0)]
    (score,) = r["pass_scores"]["devils"]
    assert score["found"] and score["miss"] == pytest.approx(15.0)
    assert score["track_error"] < 0.5 and score["speed_error"] < 0.01
    assert score["heading_error_deg"] < 0.5 and score["charge_error"] < 0.05
    assert r["pass_scores"]["false_detections"] == [] and len(r["passes"]) == 1
    json.dumps(r, allow_nan=False)
    assert json.dumps(r, sort_keys=True) == json.dumps(passing_run(), sort_keys=True)


def test_new_parameters_stay_out_of_earlier_records():
    dump = Params().model_dump(mode="json")
    assert not set(ARRAY_PARAMS) & set(dump)
    r = CMD.run({"steps": 3}, 0)
    assert not {"passes", "pass_scores", "sources", "source_scores", "posts"} & set(r)
    assert (
        "formation" in Params(strategy="array", estimator="passes", formation="grid").model_dump()
    )


@pytest.mark.parametrize(
    "bad, field",
    [
        ({"strategy": "array"}, "strategy"),
        ({"estimator": "passes"}, "strategy"),
        (
            {"strategy": "array", "estimator": "passes", "robots": 5, "formation_spacing": 40.0},
            "formation_spacing",
        ),
        ({"formation": "circle"}, "formation"),
        ({"join_tracks": True}, "join_tracks"),
        ({"reform_downwind": 25.0}, "reform_downwind"),
        (
            {"strategy": "array", "estimator": "passes", "reform_downwind": -1.0},
            "reform_downwind",
        ),
    ],
)
def test_bad_array_input_names_the_field(bad, field):
    with pytest.raises(InputError) as info:
        CMD.run({"steps": 2, **bad}, 0)
    assert info.value.field == field


def test_the_validation_anomaly_sweep_keeps_its_run_keys():
    """The committed validation study resumes by run key: every new anomaly parameter stays
    out of the dump at its default, so the sweep's 320 keys are the ones it was run with."""
    import hashlib
    from pathlib import Path

    from marsbullet.sweep.sweepfile import load_sweep

    path = Path(__file__).resolve().parents[2] / "experiments" / "validation" / "anomaly.toml"
    keys = sorted(t.key for t in load_sweep(path).tasks)
    assert len(keys) == 320
    digest = hashlib.sha256("".join(keys).encode()).hexdigest()
    assert digest == "ae8ec35831e3fc74bee2184b6c32c96bd179b8f2a4a7a1a009f56e40aa25de7d"


def test_the_array_re_forms_downwind_after_a_detection_and_not_before():
    """With reform_downwind the posts move 30 m along the fitted heading (20 deg) once the
    pass is fitted; until then every robot, once parked, stays on its first post."""
    r = passing_run(reform_downwind=30.0, record_tracks=True, extra_steps=40)
    first = np.array(r["posts"])
    (move,) = r["reforms"]
    assert move["heading_deg"] == pytest.approx(20.0, abs=0.5)
    assert move["t"] == r["pass_fits"][0]["t1"]  # as the event's fit comes in
    shift = np.array(move["centre"]) - first.mean(0)
    a = math.radians(move["heading_deg"])
    np.testing.assert_allclose(shift, 30.0 * np.array([math.cos(a), math.sin(a)]), atol=1e-9)
    tracks = np.array(r["tracks"])  # robot, step (0: the start), cell
    k_move = round(move["t"] / 5.0)  # the step after which the posts moved
    cells = np.floor(first).astype(int)
    for k in range(5):
        parked = np.flatnonzero((tracks[k, : k_move + 1] == cells[k]).all(axis=1))
        assert len(parked) > 0 and (tracks[k, parked[0] : k_move + 1] == cells[k]).all()
        moved = np.floor(first[k] + shift).astype(int)
        assert (tracks[k, -1] == moved).all()  # parked again on the moved post
    # the pass is still found, scored about where the formation first stood
    (score,) = r["pass_scores"]["devils"]
    assert score["found"] and score["miss"] == pytest.approx(15.0)
    # without the option the posts never move
    plain = passing_run(record_tracks=True, extra_steps=40)
    assert "reforms" not in plain
    assert (np.array(plain["tracks"])[:, -1] == cells).all()


def test_re_forming_stops_at_the_site_edge():
    from marsbullet.brain.anomaly.array import ArrayTeam
    from marsbullet.brain.anomaly.passes import PassFitter

    posts = np.array([[80.0, 50.0], [90.0, 50.0], [85.0, 60.0]])
    team = ArrayTeam(posts, PassFitter(), reform=50.0, site=(100.0, 100.0))
    team._reform(10.0, 0.0)  # east, 50 m: the easternmost post stops half a cell inside
    np.testing.assert_allclose(team.posts, posts + np.array([9.5, 0.0]))
    assert team.post_cells[1] == (99, 50) and len(team.reforms) == 1
    team._reform(20.0, 0.0)  # at the edge already: no move, none recorded
    assert len(team.reforms) == 1
    team._reform(30.0, 90.0)  # north, along the eastern edge: 39.5 m of the 50
    np.testing.assert_allclose(team.posts, posts + np.array([9.5, 39.5]))
    np.testing.assert_allclose(team.first_posts, posts)
