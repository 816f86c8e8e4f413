"""Small rigid-body helpers on PyBullet's (x, y, z, w) quaternions, in plain Python.

Plain floats, not numpy: these run once per rover per control step, where numpy's per-call
overhead would cost more than the arithmetic (the 15 % overhead budget, docs/physics.md).
The cell <-> world conversion lives in :mod:`marsbullet.terrain.heightfield` (one place).
"""

from __future__ import annotations

import math
from typing import NamedTuple

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def rotate(q: Quat, v: Vec3) -> Vec3:
    """Rotate vector ``v`` by unit quaternion ``q`` (x, y, z, w)."""
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 q_vec x v ; v' = v + w t + q_vec x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def yaw_of(q: Quat) -> float:
    """Heading [rad] of the body x axis projected on the ground plane."""
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def tilt_of(q: Quat) -> float:
    """Angle [rad] between the body z axis and world up (0 = level, pi/2 = on its side)."""
    x, y, _, _ = q
    up_z = 1.0 - 2.0 * (x * x + y * y)
    return math.acos(max(-1.0, min(1.0, up_z)))


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def yaw_quat(yaw: float) -> Quat:
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


class Pose(NamedTuple):
    """A rover pose: base-link origin (axle centre) in world metres, heading and tilt [rad].

    A NamedTuple rather than a frozen dataclass: one is built per rover per control step."""

    x: float
    y: float
    z: float
    yaw: float
    tilt: float = 0.0

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)

    def as_dict(self) -> dict[str, float]:
        return self._asdict()
