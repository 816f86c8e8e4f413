"""Radios: range + line of sight between antenna frames, dropout, bandwidth-limited exchanges.

Each rover (and the base) carries two radios (paper: long-range low-bandwidth for requests,
short-range high-bandwidth for data). A link is up when the antennas are within range and the
straight line between them clears the terrain, decided by ``rayTestBatch`` against the same
heightfield the wheels drive on. Rays carry a collision mask that hits only the terrain group,
so hits on the two end rovers (and on any other rover: a 0.5 m rover is small next to the
first Fresnel zone of a UHF link, ~3 m at 100 m and 914 MHz) are ignored. Rays go in chunks
under PyBullet's 16384-per-call limit.

Defaults follow Ingenuity's link (Chahat et al. 2020): ~1 km at 20 kbit/s in its
low-rate mode and ~250 m at 250 kbit/s in its high-rate mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marsbullet.core.errors import InputError

MAX_RAYS = 16_000  # per rayTestBatch call; PyBullet's hard limit is 16384
TERRAIN_GROUP = 1  # collision filter group bit of the terrain
BODY_GROUP = 2  # rovers and stations: collide with everything, invisible to radio rays


@dataclass(frozen=True)
class RadioSpec:
    name: str
    range: float  # [m]
    bandwidth: float  # [bytes/s]
    dropout: float = 0.0  # probability a link check fails although range and sight are fine

    def __post_init__(self) -> None:
        if not self.range > 0:
            raise InputError(f"radio.{self.name}.range", "must be > 0 m")
        if not self.bandwidth > 0:
            raise InputError(f"radio.{self.name}.bandwidth", "must be > 0 bytes/s")
        if not 0.0 <= self.dropout < 1.0:
            raise InputError(f"radio.{self.name}.dropout", "must be in [0, 1)")


LONG_RANGE = RadioSpec("long", range=1000.0, bandwidth=20_000 / 8)
SHORT_RANGE = RadioSpec("short", range=250.0, bandwidth=250_000 / 8)


def rays_clear(client, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(N,) bool: segment k from ``starts[k]`` to ``ends[k]`` misses the terrain."""
    starts = np.asarray(starts, np.float64).reshape(-1, 3)
    ends = np.asarray(ends, np.float64).reshape(-1, 3)
    clear = np.ones(len(starts), dtype=bool)
    for lo in range(0, len(starts), MAX_RAYS):
        hits = client.rayTestBatch(
            starts[lo : lo + MAX_RAYS].tolist(),
            ends[lo : lo + MAX_RAYS].tolist(),
            collisionFilterMask=TERRAIN_GROUP,
        )
        clear[lo : lo + len(hits)] = [h[0] < 0 for h in hits]
    return clear


class Transfer:
    """A data exchange over one radio: progresses while the link is up, at the bandwidth."""

    def __init__(self, a, b, radio: RadioSpec, nbytes: float, t_start: float) -> None:
        if nbytes < 0:
            raise InputError("nbytes", "must be >= 0")
        self.a, self.b, self.radio = a, b, radio
        self.nbytes = float(nbytes)
        self.sent = 0.0
        self.t_start = t_start
        self.t_done: float | None = None if nbytes > 0 else t_start
        self.time_down = 0.0  # [s] spent waiting for the link

    @property
    def done(self) -> bool:
        return self.t_done is not None

    @property
    def progress(self) -> float:
        return 1.0 if self.nbytes == 0 else min(1.0, self.sent / self.nbytes)

    def advance(self, t_end: float, dt: float, up: bool) -> None:
        if self.done:
            return
        if not up:
            self.time_down += dt
            return
        need = self.nbytes - self.sent
        can = self.radio.bandwidth * dt
        if can >= need:  # finishes inside this period: record the exact instant
            self.sent = self.nbytes
            self.t_done = t_end - dt + need / self.radio.bandwidth
        else:
            self.sent += can


def expected_duration(radio: RadioSpec, nbytes: float) -> float:
    """Seconds an exchange of ``nbytes`` takes on an uninterrupted link."""
    return nbytes / radio.bandwidth if math.isfinite(nbytes) else math.inf
