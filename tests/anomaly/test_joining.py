"""One devil, one track: tracks of consecutive listening events joined when they continue."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marsbullet.brain.anomaly.array import ArrayTeam
from marsbullet.brain.anomaly.joining import TrackJoin, fuse
from marsbullet.brain.anomaly.passes import PassFitter, Source
from marsbullet.episode.devils import score_passes
from marsbullet.fields import DustDevil

#: The true devil: born at t = 0 at (100, 200), 5 m/s along +x, 1 m/s along +y, 30 min.
TRUE = DustDevil(100.0, 200.0, 5000.0, 5.0, 1.0, 75.0, 0.0, 1800.0)


def fit_of(
    devil: DustDevil,
    t_ref: float,
    window: tuple[float, float],
    error=(0.0, 0.0, 0.0, 0.0),
    sigma=(0.5, 0.01),
    strength: float | None = None,
) -> Source:
    """A synthetic event fit of ``devil``: its state at ``t_ref`` plus ``error`` (x, y, vx,
    vy), stated errors ``sigma`` (position [m], velocity [m/s]) and a window."""
    x, y = devil.position(t_ref)
    cov = np.diag([sigma[0] ** 2, sigma[0] ** 2, sigma[1] ** 2, sigma[1] ** 2])
    return Source(
        float(x + error[0]),
        float(y + error[1]),
        devil.vx + error[2],
        devil.vy + error[3],
        devil.strength if strength is None else strength,
        devil.height,
        t_ref,
        cov,
        {"x": sigma[0], "y": sigma[0], "strength_rel": 0.05, "charge_rel": 0.1},
        *window,
    )


def through(point, t: float, v, strength: float = 5000.0) -> DustDevil:
    """A devil at ``point`` at time ``t`` moving at ``v`` (born at t = 0)."""
    return DustDevil(point[0] - v[0] * t, point[1] - v[1] * t, strength, v[0], v[1])


# the first event's window ends at 905 s, the next (opened at 905 s) is fitted from 845 s
FIRST = fit_of(TRUE, 400.0, (0.0, 905.0), error=(0.4, -0.3, 0.004, -0.003))
SECOND = fit_of(TRUE, 1300.0, (845.0, 1800.0), error=(-0.5, 0.2, -0.005, 0.002))
T_B = (905.0 + 845.0) / 2.0


def test_two_event_fits_of_one_devil_are_joined_into_one_track():
    join = TrackJoin()
    assert join.distance2(FIRST, SECOND, T_B) < 1.0
    assert join.pairs([FIRST], [SECOND], T_B) == [(0, 0)]
    one = fuse(FIRST, SECOND)
    assert (one.t_on, one.t_off) == (0.0, 1800.0)  # the window spans both events
    # the fused track is where the devil is over both events, within its stated error,
    # and known better than either fit alone
    for t in (200.0, 900.0, 1600.0):
        err = one.position(t) - TRUE.position(t)
        assert err @ np.linalg.solve(one.position_cov(t), err) < 9.0
        for single in (FIRST, SECOND):
            assert np.trace(one.position_cov(t)) < np.trace(single.position_cov(t))
    assert one.speed == pytest.approx(math.hypot(5.0, 1.0), rel=1e-3)
    assert one.sigma["x"] < FIRST.sigma["x"] and "speed" in one.sigma
    # fusion does not depend on which fit comes first (the motion is linear)
    other = fuse(SECOND, FIRST)
    np.testing.assert_allclose(other.position(900.0), one.position(900.0), atol=1e-9)


@pytest.mark.parametrize(
    "later",
    [
        # a second devil 200 m to the side, the same speed and heading
        fit_of(DustDevil(100.0, 400.0, 5000.0, 5.0, 1.0), 1300.0, (845.0, 1800.0)),
        # where the first devil is at the boundary, but heading 90 degrees off
        fit_of(through(TRUE.position(T_B), T_B, (-1.0, 5.0)), 1300.0, (845.0, 1800.0)),
        # where it would be, but three times as strong
        fit_of(TRUE, 1300.0, (845.0, 1800.0), strength=15000.0),
        # where it would be, but born 5 min after the first one died
        fit_of(TRUE, 1300.0, (1205.0, 1800.0)),
        # 40 m along its track from where the first devil would be: 4 sigma of the floor
        fit_of(TRUE, 1300.0, (845.0, 1800.0), error=(40.0 * 5 / 26**0.5, 40.0 / 26**0.5, 0, 0)),
    ],
    ids=["beside", "heading", "strength", "born after death", "ahead"],
)
def test_two_different_devils_are_not_joined(later):
    assert TrackJoin().pairs([FIRST], [later], T_B) == []


def test_the_array_reports_a_long_lived_devil_once():
    """Three events: the long-lived devil in the first two, a second devil appearing in the
    second; the array keeps two tracks and the scoring finds each devil once, no false."""
    other = DustDevil(50.0, 800.0, 3000.0, 4.0, -2.0, 75.0, 600.0, 900.0)
    posts = np.array([[1000.0, 500.0], [1025.0, 500.0], [1000.0, 525.0]])
    team = ArrayTeam(posts, PassFitter(), join=TrackJoin())
    assert team._join([FIRST], -55.0, 905.0) == 0
    second_other = fit_of(other, 1100.0, (845.0, 1500.0), error=(0.3, 0.1, 0.0, 0.0))
    assert team._join([second_other, SECOND], 845.0, 1800.0) == 1
    assert len(team.tracks) == 2 and team.tracks[-1].t_on == 0.0  # the joined track is newest
    scores = score_passes(team.tracks, [TRUE, other], posts.mean(0), (0.0, 1800.0), 50.0)
    assert [d["found"] for d in scores["devils"]] == [True, True]
    assert scores["false_detections"] == []
    # without joining the same fits give the long-lived devil two tracks: one is false
    plain = [FIRST, second_other, SECOND]
    scores = score_passes(plain, [TRUE, other], posts.mean(0), (0.0, 1800.0), 50.0)
    assert len(scores["false_detections"]) == 1


def test_an_event_between_breaks_the_chain():
    """Only consecutive events join: an event that kept no track in between resets it."""
    team = ArrayTeam(np.zeros((3, 2)), PassFitter(), join=TrackJoin())
    team._join([FIRST], -55.0, 905.0)
    team._join([], 845.0, 1000.0)
    assert team._join([SECOND], 940.0, 1800.0) == 0 and len(team.tracks) == 2


def _slow_pass(join: bool) -> dict:
    """A 1 m/s devil passing 30 m from a grid array (campaign settings), listened to in
    events of at most 300 s: the pass spans three events."""
    from marsbullet.missions.anomaly import Params, prepare
    from marsbullet.missions.prepared import run_prepared

    u = np.array([math.cos(math.radians(10.0)), math.sin(math.radians(10.0))])
    x0 = np.array([500.0, 500.0]) + 30.0 * np.array([-u[1], u[0]]) - 400.0 * u
    p = Params(
        strategy="array",
        estimator="passes",
        formation="grid",
        field="physical",
        mill_sigma=7.0,
        mill_offset=30.0,
        robots=5,
        width=1000,
        height=1000,
        start_radius=0.02,
        steps=200,
        record_tracks=False,
        track_lifetimes=True,
        join_tracks=join,
        devil_list=[dict(x=x0[0], y=x0[1], vx=u[0], vy=u[1], t_start=200.0)],
    )
    prep = prepare(p, 0)
    prep.episode.team.max_event_s = 300.0
    return run_prepared(prep)


@pytest.mark.slow
def test_a_pass_split_over_events_is_one_track_when_joined():
    plain, joined = _slow_pass(False), _slow_pass(True)
    assert len(plain["pass_fits"]) == len(joined["pass_fits"]) >= 3
    assert sum(f["joined"] for f in joined["pass_fits"]) >= 2
    (score,) = joined["pass_scores"]["devils"]
    assert score["found"] and score["track_error"] < 1.0
    track = joined["passes"][score["track"]]
    assert track["t_on"] < 300.0 and track["t_off"] > 900.0  # one track over all three events
    n_false = len(joined["pass_scores"]["false_detections"])
    assert n_false <= len(plain["pass_scores"]["false_detections"]) - 2
