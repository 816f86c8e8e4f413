import math

import numpy as np
import pytest
from scipy import stats

from marsbullet.brain.anomaly import (
    NEIGHBOURS,
    ExtendedGradients,
    GradientMap,
    GradientPolicy,
    Gradients,
    NonlinearLeastSquares,
    RobotReadings,
    aggregate_gradients,
    choose_cluster,
    cluster_endpoints,
    estimate_strength,
    extended_lines,
    make_estimator,
    plane_gradient,
)
from marsbullet.fields import DustDevil, PaperField

SRC = np.array([37.3, 61.8])


def _exact_gradients(points, s=25.0, src=SRC):
    """Closed-form rows for E = s/r^2: anchor, ascent gradient, field, |gradient|."""
    d = src - points
    r = np.hypot(*d.T)
    e = s / r**2
    vec = 2 * s * d / r[:, None] ** 4
    return Gradients(points, vec, e, np.linalg.norm(vec, axis=1))


def _knowledge(points, field, t=0.0, step0=0, radius=2.5):
    k = RobotReadings(grads=GradientMap(radius=radius))
    for n, (x, y) in enumerate(points):
        k.observe(x, y, t, float(field.value(np.array([x, y, 0.0]), t)), step0 + n)
    return k


def test_lines_end_on_source_when_scaling_factor_matches_strength():
    pts = np.array([[10.0, 10.0], [80.0, 20.0], [40.0, 90.0], [36.0, 60.0], [5.0, 95.0]])
    # S = 25 and factor 5: length 5/sqrt(S/r^2) = r.
    _, ends, used = extended_lines(_exact_gradients(pts, 25.0), scaling_factor=5.0)
    assert len(used) == 5
    # Within millimetres: the paper's +1e-6 in the length is the only deviation.
    np.testing.assert_allclose(ends, np.tile(SRC, (5, 1)), atol=5e-3)
    # General S: a factor of sqrt(S) does the same; the paper's 5 then reaches 5/sqrt(S) of r.
    g = _exact_gradients(pts, 25_000.0)
    _, ends, _ = extended_lines(g, scaling_factor=math.sqrt(25_000.0))
    np.testing.assert_allclose(ends, np.tile(SRC, (5, 1)), atol=1e-5)
    g_exact = Gradients(g.xy, g.vec, g.field - 1e-6, g.norm)  # cancel the +1e-6 exactly
    _, ends, _ = extended_lines(g_exact, scaling_factor=math.sqrt(25_000.0))
    np.testing.assert_allclose(ends, np.tile(SRC, (5, 1)), atol=1e-9)
    _, ends, _ = extended_lines(g, scaling_factor=5.0)
    frac = np.hypot(*(ends - pts).T) / np.hypot(*(SRC - pts).T)
    np.testing.assert_allclose(frac, 5 / math.sqrt(25_000.0), rtol=1e-6)


def test_zero_gradient_gives_no_line():
    g = Gradients(np.zeros((2, 2)), np.array([[0.0, 0.0], [1.0, 0.0]]), np.ones(2), np.ones(2))
    _, ends, used = extended_lines(g)
    assert list(used) == [1]
    np.testing.assert_allclose(ends[0], [5.0 / math.sqrt(1 + 1e-6), 0.0])


def test_plane_gradient_exact_on_a_plane_and_minimum_norm_on_a_line():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-2, 2, (12, 2))
    vals = 3.0 + 0.7 * xy[:, 0] - 1.9 * xy[:, 1]
    np.testing.assert_allclose(plane_gradient(xy, vals, np.zeros(2)), [0.7, -1.9])
    line = np.column_stack([np.arange(4.0), np.arange(4.0)])  # along (1, 1)
    g = plane_gradient(line, 2.0 * line[:, 0], np.zeros(2))
    np.testing.assert_allclose(g, [1.0, 1.0])  # only the along-track slope is seen
    assert plane_gradient(np.zeros((3, 2)), np.ones(3), np.zeros(2)) is None


def test_estimated_gradients_from_readings_point_at_the_source():
    field = PaperField([DustDevil(*SRC, 25.0)])
    grid = [(x + 0.5, y + 0.5) for x in range(14, 19) for y in range(19, 24)]
    k = _knowledge(grid, field, radius=1.5)
    g = k.grads.gradients()
    assert len(g) == 25
    _, ends, _ = extended_lines(g, scaling_factor=5.0)
    # Interior cells see a symmetric 3x3 stencil (a central difference): endpoints within 5 cm
    # of the source ~45 m away; one-sided edge cells are biased but stay within 1 m.
    miss = np.hypot(*(ends - SRC).T).reshape(5, 5)
    assert miss[1:4, 1:4].max() < 0.05
    assert miss.max() < 1.0
    pred = ExtendedGradients(eps=1.0, min_samples=2).predict(k)
    assert math.hypot(pred.x - SRC[0], pred.y - SRC[1]) < 0.15
    assert pred.strength == pytest.approx(25.0, rel=0.02)


def test_gradient_map_only_updates_nearby_cells_and_keys_by_cell():
    field = PaperField([DustDevil(50.0, 50.0, 1000.0)])
    k = _knowledge([(10.5, 10.5), (11.5, 10.5), (10.5, 11.5)], field)
    before = k.grads.gradients().vec.copy()
    k.observe(80.5, 80.5, 0.0, 1.0, 9)  # far away: no neighbours, no gradient there
    np.testing.assert_array_equal(k.grads.gradients().vec, before)
    assert k.grads.gradient_at(80.7, 80.2) is None
    assert k.grads.gradient_at(10.9, 10.1) is not None
    k.observe(10.5, 10.5, 0.0, 5.0, 10)  # a revisit averages into the same cell
    assert len(k.grads.gradients()) == 3


def test_trimmed_strength_matches_scipy_and_uses_recent_readings():
    rng = np.random.default_rng(3)
    src = np.array([0.0, 0.0])
    pos = rng.uniform(10, 30, (40, 2))
    s_true = 500.0
    vals = s_true / np.hypot(*pos.T) ** 2 * (1 + 0.1 * rng.standard_normal(40))
    vals[-1] *= 50  # an outlier among the recent ones is trimmed away
    steps = np.arange(40)
    got = estimate_strength(pos, vals, steps, src, n_recent=20, trim=0.2)
    recent = slice(20, 40)
    expect = stats.trim_mean(vals[recent] * np.hypot(*pos[recent].T) ** 2, 0.2)
    assert got == pytest.approx(expect, rel=1e-12)
    assert abs(got - s_true) / s_true < 0.1
    # Older readings do not matter; the min-distance filter drops the close ones first.
    vals2 = vals.copy()
    vals2[:20] = 1e9
    assert estimate_strength(pos, vals2, steps, src) == pytest.approx(got, rel=1e-12)
    near = np.vstack([pos, [[0.5, 0.0]]])
    assert estimate_strength(
        near, np.append(vals, 1e6), np.append(steps, 40), src, min_distance=5.0
    ) == pytest.approx(got)
    assert estimate_strength(pos[:0], vals[:0], steps[:0], src) is None


def test_sharing_adds_top5_of_other_robots_only():
    own = Gradients(np.zeros((2, 2)), np.ones((2, 2)), np.array([1.0, 2.0]), np.ones(2))
    a = Gradients(np.full((4, 2), 1.0), np.ones((4, 2)), np.array([9.0, 3.0, 7.0, 0.5]), np.ones(4))
    b = Gradients(np.full((3, 2), 2.0), np.ones((3, 2)), np.array([8.0, 6.0, 4.0]), np.ones(3))
    agg = aggregate_gradients(own, [a, b], top_n=5)
    assert list(agg.field) == [1.0, 2.0, 9.0, 8.0, 7.0, 6.0, 4.0]
    assert list(aggregate_gradients(own, [a, b], top_n=0).field) == [1.0, 2.0]
    # Ranking by gradient magnitude instead of field.
    c = Gradients(np.zeros((2, 2)), np.ones((2, 2)), np.array([1.0, 5.0]), np.array([7.0, 0.1]))
    assert list(aggregate_gradients(own, [c], top_n=1, magnitude="gradient").field) == [
        1.0,
        2.0,
        1.0,
    ]


def test_sharing_changes_the_prediction_input():
    field = PaperField([DustDevil(*SRC, 25_000.0)])
    far = _knowledge([(5.5 + i, 5.5) for i in range(6)], field)
    near = _knowledge([(30.5 + i, 60.5) for i in range(6)], field)
    est = ExtendedGradients()
    alone = est.predict(far)
    shared = est.predict(far, [near], share=True)
    assert alone.info["lines"] == 6 and shared.info["lines"] == 11
    # The near robot's strong gradients form the "strongest" cluster: the prediction moves there.
    d_alone = math.hypot(alone.x - SRC[0], alone.y - SRC[1])
    d_shared = math.hypot(shared.x - SRC[0], shared.y - SRC[1])
    assert d_shared < 10 < d_alone


def test_cluster_choice_rules():
    ends = np.array([[0, 0], [0.5, 0], [0.2, 0.3], [10, 10], [10.4, 10], [50, 50]], float)
    labels = cluster_endpoints(ends, eps=1.0, min_samples=2)
    assert labels[5] == -1 and labels[0] == labels[1] == labels[2] != labels[3]
    w = np.array([1, 1, 1, 5, 5, 100.0])
    c, lab = choose_cluster(ends, labels, w, "largest")
    np.testing.assert_allclose(c, ends[:3].mean(axis=0))
    c, lab = choose_cluster(ends, labels, w, "strongest")
    np.testing.assert_allclose(c, [10.2, 10.0])  # noise point never wins
    c, lab = choose_cluster(ends[5:], np.array([-1]), w[5:], "largest")
    assert lab == -1 and list(c) == [50, 50]
    with pytest.raises(ValueError):
        choose_cluster(ends, labels, w, "nearest")


def test_policy_follows_gradient_within_45_degrees_and_random_share():
    pol = GradientPolicy(p_random=0.2, deviation_deg=45.0)
    rng = np.random.default_rng(0)
    grad = np.array([1.0, 0.2])  # ~11° above +x
    moves = [pol.choose(grad, list(NEIGHBOURS), rng) for _ in range(4000)]
    counts = {m: moves.count(m) for m in NEIGHBOURS}
    # Deliberate moves land on (1,0) or (1,1) (heading 11°±45° rounds to 0° or 45°, plus -45°
    # for headings below -22.5°). Random moves are 20 % spread over all 8.
    off_axis = sum(counts[m] for m in NEIGHBOURS if m not in ((1, 0), (1, 1), (1, -1)))
    assert 0.13 < off_axis / 4000 / (5 / 8) < 0.27
    assert counts[(1, 0)] > counts[(1, 1)] > counts[(1, -1)]
    no_dev = GradientPolicy(p_random=0.0, deviation_deg=0.0)
    assert {no_dev.choose(grad, list(NEIGHBOURS), rng) for _ in range(50)} == {(1, 0)}
    # At an edge the closest allowed direction is taken; no gradient -> random.
    assert no_dev.choose(np.array([1.0, 0.0]), [(0, 1), (-1, 0), (1, 1)], rng) == (1, 1)
    assert no_dev.choose(None, [(0, 1)], rng) == (0, 1)
    with pytest.raises(ValueError):
        GradientPolicy(p_random=1.5)


def test_nls_recovers_source_from_noise_free_readings():
    field = PaperField([DustDevil(*SRC, 25_000.0)])
    track = [(15.5 + i, 40.5 + 0.5 * i) for i in range(20)] + [(34.5, 40.5 + i) for i in range(6)]
    k = _knowledge(track, field)
    pred = NonlinearLeastSquares().predict(k)
    assert math.hypot(pred.x - SRC[0], pred.y - SRC[1]) < 1e-3
    assert pred.strength == pytest.approx(25_000.0, rel=1e-4)


def test_nls_moving_tracks_a_moving_source():
    devil = DustDevil(20.0, 30.0, 25_000.0, vx=0.5, vy=0.25)
    field = PaperField([devil])
    a, b = RobotReadings(), RobotReadings()
    for n in range(30):  # two robots on L-shaped tracks either side of the devil's path
        t = 2.0 * n
        for k, (x, y) in ((a, (60.5 - n, 60.5)), (b, (55.5, 10.5 + n))):
            k.observe(x, y, t, float(field.value(np.array([x, y, 0.0]), t)), n)
    pred = make_estimator("nls_moving", fit_offset=False).predict(a, [b], share=True)
    now = devil.position(58.0)
    assert math.hypot(pred.x - now[0], pred.y - now[1]) < 0.05
    np.testing.assert_allclose(pred.info["velocity"], [0.5, 0.25], atol=0.01)
    # A static model cannot explain the same readings as well.
    static = make_estimator("nls", fit_offset=False).predict(a, [b], share=True)
    assert static.info["chi2"] > 100 * max(pred.info["chi2"], 1e-12)


def test_nls_fits_per_mill_offsets():
    field = PaperField([DustDevil(*SRC, 25_000.0)])
    track = [(15.5 + i, 40.5 + 0.5 * i) for i in range(20)] + [(34.5, 40.5 + i) for i in range(6)]
    k = RobotReadings()
    for n, (x, y) in enumerate(track):
        k.observe(x, y, 0.0, float(field.value(np.array([x, y, 0.0]))) + 30.0, n)
    pred = NonlinearLeastSquares(fit_offset=True).predict(k)
    assert math.hypot(pred.x - SRC[0], pred.y - SRC[1]) < 1e-3
    assert pred.info["offsets"][0] == pytest.approx(30.0, abs=1e-3)
    naive = NonlinearLeastSquares(fit_offset=False).predict(k)
    assert math.hypot(naive.x - SRC[0], naive.y - SRC[1]) > 0.1


def test_make_estimator_names():
    assert make_estimator("extended_gradients").name == "extended_gradients"
    assert make_estimator("nls").name == "nls"
    with pytest.raises(ValueError):
        make_estimator("kalman")


def test_team_runs_on_continuous_positions_like_a_physics_body():
    # A body that lands near (not on) cell centres, as a driven rover would: the same brain
    # still homes in on the devil and locates it.
    from marsbullet.brain.anomaly import AnomalyTeam

    field = PaperField([DustDevil(*SRC, 25_000.0)])
    team = AnomalyTeam(2, GradientPolicy(), ExtendedGradients(), share=True)
    rng = np.random.default_rng(5)
    pos = [np.array([20.3, 20.8]), np.array([70.6, 30.1])]
    for i in range(2):
        team.observe(i, *pos[i], 0.0, float(field.value(np.array([*pos[i], 0.0]))), -1)
    for step in range(90):
        for i in range(2):
            off = team.decide(i, *pos[i], list(NEIGHBOURS), rng)
            pos[i] = pos[i] + np.array(off) + rng.normal(0, 0.15, 2)
            team.observe(
                i, *pos[i], float(step), float(field.value(np.array([*pos[i], 0.0]))), step
            )
    preds = team.predict()
    assert all(p.located for p in preds)
    team_pred = AnomalyTeam.team_prediction(preds)
    assert math.hypot(team_pred.x - SRC[0], team_pred.y - SRC[1]) < 3.0
    assert team_pred.strength == pytest.approx(np.mean([p.strength for p in preds]))
    assert not AnomalyTeam.team_prediction([preds[0].__class__()]).located
