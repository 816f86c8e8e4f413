"""The pass estimator: tracks of devils passing standing mills, from their time series."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marsbullet.brain.anomaly.passes import (
    PassFitter,
    Series,
    detect_pulses,
    group_pulses,
    lorentzian_fit,
    noise_level,
)
from marsbullet.fields import DustDevil, FieldMill, make_field

CENTRE = np.array([200.0, 200.0])
LINE = CENTRE + np.array([[0.0, -50], [0, -25], [0, 0], [0, 25], [0, 50]])
SPREAD = CENTRE + np.array([[-30.0, -30], [30, -30], [30, 30], [-30, 30], [0, 0]])


def passing(speed, heading_deg, miss, t_ca, strength=5000.0, height=75.0):
    """A devil whose track passes ``miss`` m left of CENTRE at time ``t_ca``."""
    a = math.radians(heading_deg)
    u = np.array([math.cos(a), math.sin(a)])
    p_ca = CENTRE + miss * np.array([-u[1], u[0]])
    x0 = p_ca - u * speed * t_ca
    devil = DustDevil(*x0, strength, vx=speed * u[0], vy=speed * u[1], height=height)
    return devil, p_ca


def record(field, posts, clocks, seed=0, sigma=7.0, offset=30.0):
    """Readings of standing mills at ``posts``; mill j samples at times ``clocks[j]``."""
    rng = np.random.default_rng(seed)
    xy, tt, vv, mm = [], [], [], []
    for j, (p, times) in enumerate(zip(posts, clocks, strict=True)):
        mill = FieldMill(sigma, float(rng.uniform(-offset, offset)))
        pts = np.array([[p[0], p[1], 0.0]])
        for t in times:
            xy.append(p)
            tt.append(t)
            vv.append(mill.measure_one(float(field.value(pts, t)[0]), rng))
            mm.append(j)
    return Series.of(xy, tt, vv, mm)


def test_noise_level_and_lorentzian_recover_what_made_them():
    rng = np.random.default_rng(3)
    t = np.arange(0, 100, 0.1)
    v = 12.0 + 400.0 / (1 + ((t - 47.0) / 6.0) ** 2) + rng.normal(0, 7.0, len(t))
    assert noise_level(v) == pytest.approx(7.0, rel=0.1)
    t0, a, w = lorentzian_fit(t, v, 12.0)
    assert (t0, a, w) == pytest.approx((47.0, 400.0, 6.0), rel=0.02)


@pytest.mark.parametrize("speed,heading,miss", [(5.0, 10.0, 20.0), (20.0, -35.0, -40.0)])
def test_a_synthetic_pass_is_recovered_within_its_stated_uncertainty(speed, heading, miss):
    devil, p_ca = passing(speed, heading, miss, t_ca=60.0)
    field = make_field("physical", [devil])
    clocks = [np.arange(0.0, 120.0, 0.1)] * len(LINE)  # 10 Hz
    series = record(field, LINE, clocks, seed=1)
    pulses = detect_pulses(series)
    assert len(group_pulses(pulses)) == 1 and {p.mill for p in pulses} == set(range(5))
    best = PassFitter(wind_deg=0.0, k_max=2).fit(series).best  # a line across the wind (+x)
    assert best is not None and best.k == 1
    src = best.sources[0]
    err = src.position(60.0) - p_ca
    cov = src.position_cov(60.0)
    # Mahalanobis distance of the position error: chi-square with 2 dof, 99.99 % at 18.4
    assert float(err @ np.linalg.solve(cov, err)) < 18.4
    assert abs(src.speed - speed) < 4 * src.sigma["speed"]
    gap = (src.heading_deg - heading + 180) % 360 - 180
    assert abs(gap) < 4 * src.sigma["heading_deg"]
    assert abs(math.log(src.strength / 5000.0)) < 4 * src.sigma["strength_rel"]
    # and the uncertainties are those of a good fit: small, but not zero
    assert 0 < math.hypot(*np.sqrt(np.diag(cov))) < 1.0


def test_the_mills_own_time_stamps_are_used():
    """Mills on their own clocks (different rates, different starts): the fit must model each
    reading at its own time. A fit of the same values on one shared clock is far off."""
    speed = 8.0
    devil, p_ca = passing(speed, 25.0, 15.0, t_ca=50.0)
    field = make_field("physical", [devil])
    rates = (10.0, 20.0, 12.5, 10.0, 16.0)
    starts = (0.0, 3.3, 7.1, 1.7, 12.9)  # s: each mill's first sample
    clocks = [s0 + np.arange(0.0, 100.0 - s0, 1.0 / r) for r, s0 in zip(rates, starts, strict=True)]
    series = record(field, SPREAD, clocks, seed=2)
    src = PassFitter(k_max=2).fit(series).best.sources[0]
    err = src.position(50.0) - p_ca
    assert float(err @ np.linalg.solve(src.position_cov(50.0), err)) < 18.4
    assert abs(src.speed - speed) < 4 * src.sigma["speed"]
    # the same readings with the time stamps thrown away (sample index at a nominal 10 Hz)
    index_time = np.concatenate([np.arange(len(c)) / 10.0 for c in clocks])
    blind = Series(series.xy, index_time, series.value, series.mill)
    wrong = PassFitter(k_max=1).fit(blind).best.sources[0]
    assert np.hypot(*(wrong.position(50.0) - p_ca)) > 5.0 or abs(wrong.speed - speed) > 1.0


def test_a_line_needs_the_wind_to_tell_a_track_from_its_mirror_image():
    devil, _p_ca = passing(8.0, 25.0, 15.0, t_ca=50.0)
    series = record(make_field("physical", [devil]), LINE, [np.arange(0.0, 100.0, 0.1)] * 5)
    right = PassFitter(wind_deg=0.0, k_max=1).fit(series).best.sources[0]
    mirror = PassFitter(wind_deg=180.0, k_max=1).fit(series).best.sources[0]
    assert abs((right.heading_deg - 25.0 + 180) % 360 - 180) < 1.0
    assert abs((mirror.heading_deg - 155.0 + 180) % 360 - 180) < 1.0  # reflected in the line


def test_the_paper_field_too():
    devil, p_ca = passing(5.0, 80.0, 10.0, t_ca=40.0, strength=25_000.0)
    field = make_field("paper", [devil])
    series = record(field, SPREAD, [np.arange(0.0, 80.0, 0.1)] * 5, seed=4)
    src = PassFitter(model="inverse_square", k_max=1).fit(series).best.sources[0]
    assert np.hypot(*(src.position(40.0) - p_ca)) < 0.5
    assert src.speed == pytest.approx(5.0, rel=0.02)
    assert src.strength == pytest.approx(25_000.0, rel=0.05)


def test_a_devil_born_and_dying_near_the_array_is_one_track_with_its_window():
    """A devil born 40 s before passing 120 m off a spread array and dying 60 s after: a track
    alone explains its birth and death steps with several wrong sources; with existence
    windows one source, the right track and the right window."""
    u = np.array([1.0, 0.2]) / math.hypot(1.0, 0.2)
    p_ca, t_ca = CENTRE + 120.0 * np.array([-u[1], u[0]]), 200.0
    x0 = p_ca - u * 5.0 * 40.0
    devil = DustDevil(*x0, 5000.0, 5 * u[0], 5 * u[1], 75.0, t_start=160.0, lifetime=100.0)
    series = record(make_field("physical", [devil]), SPREAD, [np.arange(0.0, 400.0, 0.05)] * 5, 2)
    plain = PassFitter(k_max=3).fit(series).best
    assert plain.k > 1  # steps read as extra devils
    best = PassFitter(k_max=3, windows=True).fit(series).best
    assert best.k == 1
    src = best.sources[0]
    assert np.hypot(*(src.position(t_ca) - p_ca)) < 2.0
    assert abs(src.speed - 5.0) < 0.25 and abs(src.strength / 5000.0 - 1) < 0.1
    assert src.t_on == pytest.approx(160.0, abs=1.0) and src.t_off == pytest.approx(260.0, abs=1.0)
    assert src.closest_approach(CENTRE) == pytest.approx(t_ca, abs=2.0)


def test_sources_off_the_site_or_too_high_are_not_admissible_and_lagged_windows_rise():
    from marsbullet.brain.anomaly.passes import Source, admissible, best_window, window_masks

    def src(x, y, h):
        return Source(x, y, 0.0, 0.0, 5000.0, h, 0.0, np.zeros((4, 4)))

    site = (0.0, 0.0, 100.0, 100.0)
    assert admissible(src(50, 50, 75), site, 150.0)
    assert not admissible(src(-459, 459, 24), site, 150.0)  # a far background
    assert not admissible(src(50, 50, 275), site, 150.0)  # a bowl the offsets absorb
    assert admissible(src(-459, 459, 275), None)
    t = np.arange(0.0, 10.0, 0.05)
    hard, lagged = window_masks(t, [(2.0, 6.0)])[0], window_masks(t, [(2.0, 6.0)], 0.1)[0]
    assert hard.sum() == pytest.approx(81) and np.all(hard[(t < 2) | (t > 6.01)] == 0)
    i = np.flatnonzero(t >= 2.0)[0]
    assert lagged[i] == 0.0 and lagged[i + 2] == pytest.approx(1 - math.exp(-1.0))
    assert lagged[np.flatnonzero(t > 6.0)[0] + 1] == pytest.approx(math.exp(-1.0), rel=1e-3)
    gain = np.where((t >= 3.0) & (t <= 4.0), -1.0, 0.2)
    assert best_window(t, gain) == pytest.approx((3.0, 4.0))
    assert best_window(t, np.ones_like(t)) is None
