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


def test_a_runs_peak_memory_is_its_own_not_the_processes_earlier_peak():
    import numpy as np

    from marsbullet.core.memory import peak_mb, reset_peak

    big = np.ones(40_000_000)  # 320 MB, touched: the process's peak is at least this
    before = peak_mb()
    del big
    if not reset_peak():
        pytest.skip("this platform cannot reset the peak (no /proc/self/clear_refs)")
    start = peak_mb()
    assert before - start > 200.0  # the window starts at today's size, not the old peak
    small = np.ones(5_000_000)  # 40 MB more is seen in the new window
    assert peak_mb() - start >= 0.9 * small.nbytes / 2**20
