"""On-board sensors: field mill on the mast, pose with optional odometry noise.

The field mill samples any :class:`marsbullet.fields.base.Field` at the mast's real 3-D
position (z above the local ground, as the protocol asks) and the simulation time. The
instrument's gain, offset, noise and saturation are the shared measurement model
:class:`marsbullet.fields.mill.FieldMill` (both bodies read fields through it); the physics
body adds what only a moving, time-stepped sensor has (REFERENCE.md; Boltek EFM-100, CS110):

* a sample rate (20 Hz): the world pauses its physics steps where a sample falls due, so the
  rate is kept exactly when 1/rate is a multiple of the physics step (else the sample is taken
  at the first physics step after it is due);
* a 0.1 s first-order response (lag) of the rotor to the ambient field, applied to the field
  before the instrument model (gain is linear, so this equals lagging the mounted field):
  ``E_lag += (E_prev - E_lag) * (1 - exp(-dt / lag))``;
* a per-instrument offset drawn once, uniformly in +-offset_max.

The world draws each rover's offset from stream ``mill`` and its noise from stream ``sensor``
(indexed by rover), the streams the grid anomaly body uses: one seed, the same instruments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from marsbullet.bodies.physics.frames import Pose, wrap_angle
from marsbullet.core.errors import InputError
from marsbullet.fields.mill import FieldMill as Instrument

MILL_NOISE = 7.5  # [V/m] 1-sigma, REFERENCE.md 5-10 V/m
MILL_OFFSET = 30.0  # [V/m] offset drawn uniformly in +-this, REFERENCE.md
MILL_SATURATION = 20_000.0  # [V/m] +-20 kV/m range, REFERENCE.md (= breakdown at Mars pressure)
MILL_RATE = 20.0  # [Hz]
MILL_LAG = 0.1  # [s]
MILL_GAIN = 2.5  # [-] mount enhancement, REFERENCE.md 2-3x


@dataclass(frozen=True)
class MillSpec:
    noise: float = MILL_NOISE
    offset_max: float = MILL_OFFSET
    saturation: float = MILL_SATURATION
    rate: float = MILL_RATE
    lag: float = MILL_LAG
    gain: float = MILL_GAIN

    def __post_init__(self) -> None:
        for name in ("noise", "offset_max", "lag"):
            if not getattr(self, name) >= 0:
                raise InputError(f"mill.{name}", "must be >= 0")
        for name in ("saturation", "rate", "gain"):
            if not getattr(self, name) > 0:
                raise InputError(f"mill.{name}", "must be > 0")


class Reading(NamedTuple):
    t: float  # [s] sim time
    x: float  # [m] mast position, world
    y: float
    z: float  # [m] above local ground
    value: float  # [V/m] instrument output
    true_value: float  # [V/m] field at the mast before the instrument (for evaluation only)


class MillSensor:
    """A field mill bound to one rover's mast; keeps its lag state and readings.

    The world samples all due mills together through a :class:`MillBank`."""

    def __init__(
        self,
        spec: MillSpec,
        offset_rng: np.random.Generator,
        noise_rng: np.random.Generator | None = None,
    ) -> None:
        self.spec = spec
        self.offset = float(offset_rng.uniform(-spec.offset_max, spec.offset_max))
        # own noise stream (as on the grid body); None: the bank's shared stream
        self.noise_rng = noise_rng
        self.instrument = Instrument(spec.noise, self.offset, spec.gain, spec.saturation)
        self.readings: list[Reading] = []
        self._state: float | None = None
        self._input = 0.0
        self._t_last = 0.0
        self._next = 0.0

    def due(self, t: float) -> bool:
        return t + 1e-9 >= self._next

    @property
    def next_due(self) -> float:
        return self._next

    def respond(self, t: float, e: float) -> float:
        """Advance the first-order lag to time ``t`` for field ``e``; return the lagged field."""
        lag = self.spec.lag
        if self._state is None or lag == 0:
            self._state = e
        else:  # exact first-order response to the input held since the last sample
            a = 1.0 - math.exp(-(t - self._t_last) / lag)
            self._state += (self._input - self._state) * a
        self._input = e
        self._t_last = t
        period = 1.0 / self.spec.rate
        self._next += period
        if self._next <= t:  # control period longer than the sample period: no backlog
            self._next = t + period
        return self._state


class MillBank:
    """All field mills of a world, sampled together (:meth:`sample`): one vectorised field
    evaluation per sample instant and one shared-instrument call per group of mills with the
    same spec, which keeps 20 Hz sensing inside a step's overhead budget (docs/physics.md)."""

    def __init__(self, field, rng: np.random.Generator) -> None:
        self.field = field
        self.rng = rng
        self._instruments: dict[tuple, Instrument] = {}

    def _instrument(self, spec: MillSpec, mills: list[MillSensor]) -> Instrument:
        key = (spec, *map(id, mills))
        inst = self._instruments.get(key)
        if inst is None:  # the shared model, with one offset per mill
            offsets = np.array([m.offset for m in mills])
            inst = Instrument(
                sigma=spec.noise, offset=offsets, gain=spec.gain, range=spec.saturation
            )
            self._instruments[key] = inst
        return inst

    def sample(
        self, t: float, mills: list[MillSensor], points: list[tuple[float, float, float]]
    ) -> None:
        """Sample ``mills`` at ``points`` (x, y, z above ground) and time ``t``."""
        true = np.asarray(self.field.value(np.array(points), t), np.float64).reshape(-1).tolist()
        lagged = [m.respond(t, e) for m, e in zip(mills, true, strict=True)]
        if mills[0].noise_rng is not None:  # per-mill streams: draws match the grid body's
            for m, e, (x, y, z), tv in zip(mills, lagged, points, true, strict=True):
                v = float(m.instrument.measure(e, m.noise_rng))
                m.readings.append(Reading(t, x, y, z, v, tv))
            return
        spec0 = mills[0].spec
        if all(m.spec is spec0 or m.spec == spec0 for m in mills):
            groups = [(spec0, list(range(len(mills))))]
        else:
            by_spec: dict[MillSpec, list[int]] = {}
            for k, m in enumerate(mills):
                by_spec.setdefault(m.spec, []).append(k)
            groups = list(by_spec.items())
        for spec, idx in groups:
            inst = self._instrument(spec, [mills[k] for k in idx])
            values = inst.measure(np.array([lagged[k] for k in idx]), self.rng).tolist()
            for k, v in zip(idx, values, strict=True):
                x, y, z = points[k]
                mills[k].readings.append(Reading(t, x, y, z, v, true[k]))


@dataclass(frozen=True)
class OdometryNoise:
    """Wheel-odometry error growth (a standard motion-noise model, Thrun et al.)."""

    per_metre: float = 0.02  # [m of error / m driven], 1 sigma
    per_radian: float = 0.02  # [rad of error / rad turned], 1 sigma
    heading_per_metre: float = 0.005  # [rad / m driven], 1 sigma


class Odometry:
    """Dead-reckoned pose: true body-frame increments corrupted by proportional noise."""

    def __init__(self, noise: OdometryNoise | None, rng: np.random.Generator) -> None:
        self.noise = noise
        self.rng = rng
        self.estimate: Pose | None = None
        self._last: Pose | None = None

    def reset(self, pose: Pose) -> None:
        self.estimate = self._last = pose

    def update(self, true_pose: Pose) -> Pose:
        if self._last is None:
            self.reset(true_pose)
        last = self._last
        self._last = true_pose
        if self.noise is None:
            self.estimate = true_pose
            return true_pose
        dx, dy = true_pose.x - last.x, true_pose.y - last.y
        c, s = math.cos(last.yaw), math.sin(last.yaw)
        fwd, side = c * dx + s * dy, -s * dx + c * dy  # increment in the old body frame
        dyaw = wrap_angle(true_pose.yaw - last.yaw)
        dist = math.hypot(fwd, side)
        n = self.noise
        e1, e2, e3 = self.rng.standard_normal(3)
        fwd += n.per_metre * dist * e1
        dyaw += n.per_radian * abs(dyaw) * e2 + n.heading_per_metre * dist * e3
        est = self.estimate
        c, s = math.cos(est.yaw), math.sin(est.yaw)
        self.estimate = Pose(
            est.x + c * fwd - s * side,
            est.y + s * fwd + c * side,
            true_pose.z,
            wrap_angle(est.yaw + dyaw),
            true_pose.tilt,
        )
        return self.estimate
