import math

import numpy as np
import pytest

from marsbullet.fields import (
    DustDevil,
    Field,
    FieldMill,
    GradientField,
    ImageChargeField,
    PaperField,
    make_field,
)


def _pts(xy, z=0.0):
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    return np.column_stack([xy, np.full(len(xy), z)])


def _numeric_grad(field, p, t=0.0, h=1e-4):
    g = np.zeros(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        g[k] = (field.value(p + e, t) - field.value(p - e, t)) / (2 * h)
    return g


def test_models_satisfy_protocols():
    for f in (PaperField([DustDevil(1, 2, 3)]), ImageChargeField([DustDevil(1, 2, 3)])):
        assert isinstance(f, Field) and isinstance(f, GradientField)


def test_paper_field_is_inverse_square_with_cap():
    f = PaperField([DustDevil(40.0, 60.0, 25_000.0)], cap=20_000.0)
    r = np.array([2.0, 5.0, 10.0, 30.0])
    v = f.value(_pts(np.column_stack([40.0 + r, np.full(4, 60.0)])))
    np.testing.assert_allclose(v, 25_000.0 / r**2)
    # Inside the core (r < sqrt(25000/20000) = 1.118 m) the field is flat at the cap.
    assert f.core_radius(f.devils[0]) == pytest.approx(math.sqrt(1.25))
    np.testing.assert_allclose(f.value(_pts([[40.0, 60.0], [40.5, 60.3]])), 20_000.0)
    # 2-D model: height does not matter.
    assert f.value(_pts([45.0, 60.0], z=3.0))[0] == pytest.approx(1000.0)


def test_paper_gradient_matches_closed_form_and_finite_difference():
    f = PaperField([DustDevil(10.0, 20.0, 25.0)])
    p = np.array([13.0, 24.0, 0.0])  # r = 5
    g = f.gradient(p)
    expected = -2 * 25.0 * np.array([3.0, 4.0]) / 5.0**4
    np.testing.assert_allclose(g[:2], expected)
    np.testing.assert_allclose(g, _numeric_grad(f, p), rtol=1e-6, atol=1e-12)
    # Gradient points towards the source (field rises towards it).
    assert np.dot(g[:2], [10 - 13.0, 20 - 24.0]) > 0
    np.testing.assert_array_equal(f.gradient(np.array([10.0, 20.0, 0.0])), 0.0)


def test_image_charge_ground_profile_and_sign():
    e0, h = 5_000.0, 75.0
    f = ImageChargeField([DustDevil(0.0, 0.0, e0, height=h)], breakdown=None)
    r = np.array([0.0, 10.0, 75.0, 300.0, 3000.0])
    v = f.value(_pts(np.column_stack([r, np.zeros_like(r)])))
    np.testing.assert_allclose(v, e0 * h**3 / (r**2 + h**2) ** 1.5, rtol=1e-12)
    assert v[0] == pytest.approx(e0)
    assert v[1] > 0.97 * e0  # flat inside r << H
    assert v[4] * 3000.0**3 == pytest.approx(e0 * h**3, rel=1e-3)  # ~1/r^3 far out
    # Net negative charge aloft for a positive ground E_z (Delory 2002).
    assert ImageChargeField.charge(f.devils[0]) < 0


def test_image_charge_matches_coulomb_sum_off_ground():
    devil = DustDevil(5.0, -3.0, 2_000.0, height=60.0)
    f = ImageChargeField([devil], breakdown=None)
    q = ImageChargeField.charge(devil)
    p = np.array([25.0, 10.0, 1.5])
    ez = 0.0
    for charge, zc in ((q, 60.0), (-q, -60.0)):
        d = p - np.array([5.0, -3.0, zc])
        ez += 8.9875517923e9 * charge * d[2] / np.linalg.norm(d) ** 3
    assert f.value(p) == pytest.approx(ez, rel=1e-9)


def test_image_charge_gradient_matches_finite_difference():
    f = ImageChargeField([DustDevil(5.0, -3.0, 4_000.0, height=50.0)], breakdown=None)
    for p in ([25.0, 10.0, 0.5], [5.0, -3.0, 0.0], [-80.0, 40.0, 2.0]):
        p = np.array(p)
        np.testing.assert_allclose(f.gradient(p), _numeric_grad(f, p, h=1e-3), rtol=1e-5, atol=1e-9)


def test_breakdown_clips_the_total():
    f = ImageChargeField([DustDevil(0, 0, 15_000.0), DustDevil(1, 0, 15_000.0)])
    v = f.value(_pts([0.5, 0.0]))
    assert v[0] == pytest.approx(20_000.0)
    np.testing.assert_array_equal(f.gradient(_pts([0.5, 0.0])), 0.0)


def test_moving_devil_lifetime_and_superposition():
    d = DustDevil(10.0, 10.0, 100.0, vx=5.0, vy=-1.0, t_start=2.0, lifetime=10.0)
    np.testing.assert_allclose(d.position(4.0), [20.0, 8.0])
    assert not d.active(1.9) and d.active(2.0) and d.active(11.9) and not d.active(12.0)
    f = PaperField([d, DustDevil(0.0, 0.0, 400.0)])
    p = _pts([20.0, 18.0])
    # At t=4 the moving devil sits at (20, 8): 10 m away; the static one at 26.9 m.
    assert f.value(p, 4.0)[0] == pytest.approx(100 / 100.0 + 400 / (20**2 + 18**2))
    assert f.value(p, 1.0)[0] == pytest.approx(400 / (20**2 + 18**2))  # not formed yet
    assert len(f.active_devils(1.0)) == 1


def test_make_field_and_validation():
    assert isinstance(make_field("paper", []), PaperField)
    assert isinstance(make_field("physical", []), ImageChargeField)
    with pytest.raises(ValueError):
        make_field("magnetic", [])
    with pytest.raises(ValueError):
        DustDevil(0, 0, 1, height=0)
    with pytest.raises(ValueError):
        PaperField([], cap=0)
    assert make_field("paper", []).value(_pts([[1, 2], [3, 4]])).shape == (2,)


def test_field_mill_model():
    rng = np.random.default_rng(0)
    ideal = FieldMill(range=None)
    np.testing.assert_array_equal(ideal.measure([1.0, -2.0], rng), [1.0, -2.0])
    biased = FieldMill(offset=30.0, gain=2.5, range=1_000.0)
    np.testing.assert_allclose(biased.measure([100.0, 900.0], rng), [280.0, 1_000.0])
    noisy = FieldMill(sigma=7.0, range=None).measure(np.zeros(20_000), np.random.default_rng(1))
    assert abs(noisy.std() - 7.0) < 0.15 and abs(noisy.mean()) < 0.15
    with pytest.raises(ValueError):
        FieldMill(sigma=-1)


@pytest.mark.parametrize("sigma, range_", [(0.0, None), (7.5, 20_000.0), (7.5, 50.0)])
def test_one_reading_is_the_array_models_reading_bit_for_bit(sigma, range_):
    # the scalar path of the physics body's inner loop: same arithmetic, same draws
    mill = FieldMill(sigma=sigma, offset=-12.5, gain=2.5, range=range_)
    values = [*np.random.default_rng(5).normal(0, 40, 500).tolist(), np.float64(1e6), 0.0]
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    one = [mill.measure_one(v, a) for v in values]
    arr = [float(mill.measure(v, b)) for v in values]
    assert one == arr and all(type(v) is float for v in one)
    if range_ == 50.0:
        assert max(one) == 50.0 and min(one) == -50.0  # saturated both ways
