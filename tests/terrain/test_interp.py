"""interp_linear replaces scipy's map_coordinates(order=1, mode="nearest") on the physics path:
it must give the same heights bit for bit (every physics run's terrain is built with it)."""

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from marsbullet.terrain.heightfield import interp_linear


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (6, 1), (2, 2), (17, 23), (64, 48)])
def test_interp_linear_is_map_coordinates_bit_for_bit(shape):
    rng = np.random.default_rng(sum(shape))
    data = rng.normal(0.0, 3.0, size=shape)
    data[rng.random(shape) < 0.1] = 0.0  # zeros and negative values: the signs of 0.0 matter
    h, w = shape
    n = 5000
    rows = rng.uniform(-3.0, h + 2.0, n)
    cols = rng.uniform(-3.0, w + 2.0, n)
    # exact grid points, the last row and column, and half-way points hit the edge cases
    rows[:500] = rng.integers(-2, h + 2, 500)
    cols[250:750] = rng.integers(-2, w + 2, 500)
    rows[750:1000] = h - 1
    cols[1000:1250] = (rng.integers(0, w, 250) + 0.5).clip(max=w - 1)
    ref = map_coordinates(data, [rows, cols], order=1, mode="nearest")
    got = interp_linear(data, rows, cols)
    assert got.dtype == ref.dtype and got.shape == ref.shape
    assert np.array_equal(got.view(np.int64), ref.view(np.int64))


def test_interp_linear_keeps_the_coordinates_shape():
    data = np.arange(12.0).reshape(3, 4)
    vv, uu = np.meshgrid(np.linspace(-1, 3, 7), np.linspace(0, 4, 5), indexing="ij")
    ref = map_coordinates(data, [vv, uu], order=1, mode="nearest")
    assert np.array_equal(interp_linear(data, vv, uu), ref)
