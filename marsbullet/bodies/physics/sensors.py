"""On-board sensors: field mill on the mast, pose with optional odometry noise.

The field mill samples any :class:`marsbullet.fields.base.Field` at the mast's real 3-D
position (z above the local ground, as the protocol asks) and the simulation time. The
instrument's gain, offset, noise and saturation are the shared measurement model
:class:`marsbullet.fields.mill.FieldMill` (both bodies read fields through it); the physics
body adds what only a moving, time-stepped sensor has (Boltek EFM-100, Campbell CS110):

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

MILL_NOISE = 7.5  # [V/m] 1-sigma; commercial mills 5-10 V/m
MILL_OFFSET = 30.0  # [V/m] offset drawn uniformly in +-this
MILL_SATURATION = 20_000.0  # [V/m] +-20 kV/m range (= breakdown at Mars pressure)
MILL_RATE = 20.0  # [Hz]
MILL_LAG = 0.1  # [s]
MILL_GAIN = 2.5  # [-] mount enhancement on a mast, 2-3x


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
        self.next_due = 0.0  # [s] when the next sample falls due (a plain attribute: polled)

    def due(self, t: float) -> bool:
        return t + 1e-9 >= self.next_due

    def respond(self, t: float, e: float) -> float:
        """Advance the first-order lag to time ``t`` for field ``e``; return the lagged field."""
        self.schedule(t)
        return self.lag(t, e)

    def schedule(self, t: float) -> None:
        """A sample is taken at ``t``: move the next due time on by one period."""
        period = 1.0 / self.spec.rate
        self.next_due += period
        if self.next_due <= t:  # control period longer than the sample period: no backlog
            self.next_due = t + period

    def lag(self, t: float, e: float) -> float:
        """The rotor's exact first-order response at ``t`` to the input held since the last
        sample, then hold ``e``; returns the lagged field."""
        lag = self.spec.lag
        if self._state is None or lag == 0:
            self._state = e
        else:
            a = 1.0 - math.exp(-(t - self._t_last) / lag)
            self._state += (self._input - self._state) * a
        self._input = e
        self._t_last = t
        return self._state


class MillBank:
    """All field mills of a world, sampled together.

    The world queues (:meth:`queue`) each sample instant as it falls due, with the mast's
    real position then, and flushes (:meth:`flush`) once per control period: one vectorised
    field evaluation per instant, and one shared-instrument call for all the period's samples
    when the mills share a spec. Noise is drawn in the same order as sampling one instant at a
    time (a generator's normals do not depend on how the draws are split), so the readings are
    the same; only the Python and numpy calls per sample are fewer (docs/physics.md)."""

    def __init__(self, field, rng: np.random.Generator) -> None:
        self.field = field
        self.rng = rng
        self._instruments: dict[tuple, Instrument] = {}
        self._pending: list[tuple[float, list[MillSensor], list[tuple[float, float, float]]]] = []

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

    def queue(
        self, t: float, mills: list[MillSensor], points: list[tuple[float, float, float]]
    ) -> None:
        """Take a sample of ``mills`` at ``points`` (x, y, z above ground) at time ``t``; its
        readings appear at the next :meth:`flush`."""
        for m in mills:
            m.schedule(t)
        self._pending.append((t, mills, points))

    def flush(self) -> None:
        """Evaluate the field and the instrument for every queued sample, in time order."""
        pending, self._pending = self._pending, []
        if not pending:
            return
        trues, lagged = [], []
        for t, mills, points in pending:
            true = self.field.value(np.array(points), t)
            true = np.asarray(true, np.float64).reshape(-1).tolist()
            trues.append(true)
            lagged.append([m.lag(t, e) for m, e in zip(mills, true, strict=True)])
        if pending[0][1][0].noise_rng is not None:
            # per-mill noise streams, as on the grid body: each mill draws from its own
            for (t, mills, points), true, lag_row in zip(pending, trues, lagged, strict=True):
                for m, e, (x, y, z), tv in zip(mills, lag_row, points, true, strict=True):
                    v = m.instrument.measure_one(e, m.noise_rng)
                    m.readings.append(Reading(t, x, y, z, v, tv))
            return
        spec0 = pending[0][1][0].spec
        if all(m.spec is spec0 or m.spec == spec0 for _, mills, _ in pending for m in mills):
            # one instrument call for the whole period, noise in sampling order
            every = [m for _, mills, _ in pending for m in mills]
            inst = self._instrument(spec0, every)
            flat = [e for row in lagged for e in row]
            values = iter(inst.measure(np.array(flat), self.rng).tolist())
            for (t, mills, points), true in zip(pending, trues, strict=True):
                for m, (x, y, z), e, v in zip(mills, points, true, values, strict=False):
                    m.readings.append(Reading(t, x, y, z, v, e))
            return
        for (t, mills, points), true, lag_row in zip(pending, trues, lagged, strict=True):
            by_spec: dict[MillSpec, list[int]] = {}
            for k, m in enumerate(mills):
                by_spec.setdefault(m.spec, []).append(k)
            for spec, idx in by_spec.items():
                inst = self._instrument(spec, [mills[k] for k in idx])
                values = inst.measure(np.array([lag_row[k] for k in idx]), self.rng).tolist()
                for k, v in zip(idx, values, strict=True):
                    x, y, z = points[k]
                    mills[k].readings.append(Reading(t, x, y, z, v, true[k]))

    def sample(
        self, t: float, mills: list[MillSensor], points: list[tuple[float, float, float]]
    ) -> None:
        """Sample ``mills`` at ``points`` (x, y, z above ground) and time ``t`` now."""
        self.queue(t, mills, points)
        self.flush()


@dataclass(frozen=True)
class OdometryNoise:
    """Wheel-odometry error growth (a standard motion-noise model, Thrun et al.)."""

    per_metre: float = 0.02  # [m of error / m driven], 1 sigma
    per_radian: float = 0.02  # [rad of error / rad turned], 1 sigma
    heading_per_metre: float = 0.005  # [rad / m driven], 1 sigma


ODOMETRY_BLOCK = 256  # control steps of odometry noise drawn per generator call


class Odometry:
    """Dead-reckoned pose: true body-frame increments corrupted by proportional noise.

    The three normals per step come from a block drawn ahead (one generator call per
    ``ODOMETRY_BLOCK`` steps, not one per step): the same numbers, in the same order, as
    drawing three at a time, since this generator is the odometry's own stream."""

    def __init__(self, noise: OdometryNoise | None, rng: np.random.Generator) -> None:
        self.noise = noise
        self.rng = rng
        self.estimate: Pose | None = None
        self._last: Pose | None = None
        self._normals: list[float] = []
        self._k = 0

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
        k, buf = self._k, self._normals
        if k + 3 > len(buf):
            buf = self._normals = self.rng.standard_normal(3 * ODOMETRY_BLOCK).tolist()
            k = 0
        e1, e2, e3 = buf[k], buf[k + 1], buf[k + 2]
        self._k = k + 3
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
