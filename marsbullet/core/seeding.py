"""One seed per run, split into independent, named random streams.

Every random part of a run (terrain, data gain, frontier choice, sensor noise, ...) draws from
its own ``numpy.random.Generator`` derived from the run seed with ``SeedSequence``. Streams are
addressed by name, so adding a new stream never changes the numbers an existing stream gives,
and the derivation does not depend on Python's salted ``hash``.
"""

from __future__ import annotations

import zlib

import numpy as np


def _key(name: str) -> int:
    return zlib.crc32(name.encode("utf-8"))


class Streams:
    """Named random streams derived from one run seed.

    >>> s = Streams(7)
    >>> a = s.rng("terrain").integers(0, 100, 3)
    >>> b = Streams(7).rng("terrain").integers(0, 100, 3)
    >>> bool((a == b).all())
    True
    """

    def __init__(self, seed: int) -> None:
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.seed = int(seed)

    def sequence(self, name: str, *index: int) -> np.random.SeedSequence:
        """The SeedSequence of stream ``name`` (optionally indexed, e.g. per robot)."""
        return np.random.SeedSequence(entropy=self.seed, spawn_key=(_key(name), *index))

    def rng(self, name: str, *index: int) -> np.random.Generator:
        """A fresh generator for stream ``name``; same seed and name give the same numbers."""
        return np.random.default_rng(self.sequence(name, *index))
