"""One seed per run, split into independent, named random streams.

Every random part of a run (terrain, data gain, frontier choice, sensor noise, ...) draws from
its own ``numpy.random.Generator`` derived from the run seed with ``SeedSequence``. Streams are
addressed by name, so adding a new stream never changes the numbers an existing stream gives,
and the derivation does not depend on Python's salted ``hash``.
"""

from __future__ import annotations

import numbers
import zlib
from typing import Any

import numpy as np


def _key(name: str) -> int:
    return zlib.crc32(name.encode("utf-8"))


#: Seeds are below 2**63: stores keep them as signed 64-bit integers (Parquet, pandas), so a
#: larger one would commit its run and then break every summary of the store.
MAX_SEED = 2**63 - 1


def check_seed(seed: Any, field: str = "seed") -> int:
    """The one seed check: an integer in 0..2**63-1 (numpy integers accepted and returned as a
    plain ``int``, so records stay JSON; bools are not numbers); InputError naming ``field``."""
    from marsbullet.core.errors import InputError

    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise InputError(field, f"must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    if not 0 <= seed <= MAX_SEED:
        raise InputError(field, f"must be in 0..2**63-1, got {seed}")
    return seed


class Streams:
    """Named random streams derived from one run seed.

    >>> s = Streams(7)
    >>> a = s.rng("terrain").integers(0, 100, 3)
    >>> b = Streams(7).rng("terrain").integers(0, 100, 3)
    >>> bool((a == b).all())
    True
    """

    def __init__(self, seed: int) -> None:
        self.seed = check_seed(seed)

    def sequence(self, name: str, *index: int) -> np.random.SeedSequence:
        """The SeedSequence of stream ``name`` (optionally indexed, e.g. per robot)."""
        return np.random.SeedSequence(entropy=self.seed, spawn_key=(_key(name), *index))

    def rng(self, name: str, *index: int) -> np.random.Generator:
        """A fresh generator for stream ``name``; same seed and name give the same numbers."""
        return np.random.default_rng(self.sequence(name, *index))
