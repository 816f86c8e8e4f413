import numpy as np
import pytest

from marsbullet.core.config import StrictModel, validate
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams


def test_streams_are_reproducible_and_independent():
    a = Streams(3).rng("terrain").random(5)
    assert np.array_equal(a, Streams(3).rng("terrain").random(5))
    assert not np.array_equal(a, Streams(4).rng("terrain").random(5))
    assert not np.array_equal(a, Streams(3).rng("gain").random(5))
    assert not np.array_equal(
        Streams(3).rng("policy", 0).random(5), Streams(3).rng("policy", 1).random(5)
    )


def test_streams_reject_negative_seed():
    with pytest.raises(ValueError):
        Streams(-1)


class _P(StrictModel):
    robots: int = 1


def test_validate_names_unknown_field():
    with pytest.raises(InputError) as info:
        validate(_P, {"robtos": 3})
    assert info.value.field == "robtos"
