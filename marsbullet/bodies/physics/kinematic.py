"""Kinematic driving on benign ground: the physics world's ``fidelity = "adaptive"``.

A rover driving along its path on open ground (hazard level <= ``kinematic_level``, 3 by
default: levels 1-3 are crossed 16 of 16 at full speed in the hazard trials, and the kinematic
crossings match the reference ones within 1 % of speed and 0.5 degrees of peak tilt) where no
other body could touch it before the next control period does not need contact dynamics: its
pose is advanced at the controller's rate-limited (v, omega), with its height and attitude
from the terrain under its support points (wheels and caster). With the default levers
(``PhysicsConfig``) that covers turning on the spot and the supervisor's manoeuvres too, and
"could touch" is the swept-footprint test of the world (``near_rule = "swept"``); with them off,
only forward driving with no other body within ``NEAR_GAP`` is kinematic. Everywhere else -
rough ground, near another rover or a station - it is simulated in full. The state is handed
over both ways: on entry the PyBullet body is taken out of collision and put to sleep (it
costs no contacts and almost no solver work), on exit it is woken at the kinematic pose with
the matching base and wheel velocities.

No PyBullet here: the ground test and the terrain pose are plain arithmetic on heights, tested
without a world (docs/physics.md, "Fidelity").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from marsbullet.bodies.physics.frames import Quat, rotate, wrap_angle

KINEMATIC_LEVEL = 3  # default highest hazard level driven kinematically (level 4 can strand)
# [m] near_rule "gap": another rover or a station this close means full physics. Two
# footprints (2 x 0.38 m) plus a second of closing at 2 x 0.2 m/s: no contact can begin while
# either is kinematic. (near_rule "swept", the default, asks the same of one control period.)
NEAR_GAP = 1.5
FULL_HOLD = 1.0  # [s] full physics at least this long after a hand-over back (settle first)
# Belly clearance [m] below which the chassis could touch a rock: full physics decides then
# (the rover's nominal clearance is 0.10 m; level-3 bump peaks reach ~0.12 m).
BELLY_MARGIN = 0.05


class BenignGround:
    """Which footprints lie wholly on ground of hazard level <= ``level``.

    ``clear(x, y)`` is true when every cell that a disc of ``radius`` metres around (x, y)
    touches is on the map and benign. The radius is the rover's footprint plus one height-vertex
    spacing, because the triangles between the last vertex of a benign cell and the first of a
    rough one reach half a spacing into the benign cell."""

    def __init__(self, hazard: np.ndarray, cell_size: float, level: int, radius: float) -> None:
        self.cell_size = float(cell_size)
        self.radius = float(radius)
        self.height, self.width = hazard.shape
        self._ok = (np.asarray(hazard) <= level).tolist()  # rows of bools: no numpy per call

    def clear(self, x: float, y: float) -> bool:
        s, r = self.cell_size, self.radius
        x0, x1 = math.floor((x - r) / s), math.floor((x + r) / s)
        y0, y1 = math.floor((y - r) / s), math.floor((y + r) / s)
        if x0 < 0 or y0 < 0 or x1 >= self.width or y1 >= self.height:
            return False
        ok = self._ok
        for cy in range(y0, y1 + 1):
            row = ok[cy]
            for cx in range(x0, x1 + 1):
                if not row[cx]:
                    return False
        return True


def footprint_radius(supports: Sequence[tuple[float, float]], wheel_radius: float) -> float:
    """Radius [m] of a disc about the base origin that holds every support and its tyre."""
    return max(math.hypot(x, y) for x, y in supports) + wheel_radius


def fit_ground_plane(
    height_xy: Callable[[float, float], float], points: Sequence[tuple[float, float]]
) -> tuple[float, float, float]:
    """Least-squares plane z = a + b x + c y through the terrain under world points (x, y),
    with x, y relative to the first point's frame origin given by the caller. Returns (a, b, c).
    Three points give the exact plane; four (skid steer) the best fit."""
    n = float(len(points))
    sx = sy = sz = sxx = syy = sxy = sxz = syz = 0.0
    for x, y in points:
        z = height_xy(x, y)
        sx += x
        sy += y
        sz += z
        sxx += x * x
        syy += y * y
        sxy += x * y
        sxz += x * z
        syz += y * z
    # centred normal equations (2 x 2 for the slopes)
    mx, my, mz = sx / n, sy / n, sz / n
    cxx, cyy, cxy = sxx / n - mx * mx, syy / n - my * my, sxy / n - mx * my
    cxz, cyz = sxz / n - mx * mz, syz / n - my * mz
    det = cxx * cyy - cxy * cxy
    if abs(det) < 1e-15:  # collinear supports: no attitude information across them
        return mz, 0.0, 0.0
    b = (cxz * cyy - cyz * cxy) / det
    c = (cyz * cxx - cxz * cxy) / det
    return mz - b * mx - c * my, b, c


def advance(
    x: float, y: float, yaw: float, v: float, w: float, dt: float, slope: float
) -> tuple[float, float, float]:
    """Diff-drive kinematics over one control period: (x, y, yaw) after ``dt`` at speed ``v``
    along the surface [m/s] and turn rate ``w`` [rad/s], on ground rising ``slope`` (rise over
    run) along the heading. Second-order accurate in ``w dt`` for constant (v, w): the run is
    taken along the mid-period heading, and the surface speed is projected onto the horizontal."""
    heading = yaw + 0.5 * w * dt
    run = v * dt / math.sqrt(1.0 + slope * slope)  # v is along the surface
    return x + run * math.cos(heading), y + run * math.sin(heading), wrap_angle(yaw + w * dt)


def terrain_pose(
    height_xy: Callable[[float, float], float],
    supports: Sequence[tuple[float, float]],
    x: float,
    y: float,
    yaw: float,
    wheel_radius: float,
) -> tuple[float, Quat, float, float]:
    """Where a rigid rover resting on the terrain with its base origin (the axle centre) above
    world (x, y) and heading ``yaw`` sits: (z of the base origin, orientation, tilt [rad],
    slope along the heading [rise over run]).

    The supports (base-frame x, y of each wheel axle and caster) are placed on the heading, the
    ground plane is fitted through the heights under them, and the base origin sits one wheel
    radius above the plane along its normal."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    pts = [(x + px * cy - py * sy, y + px * sy + py * cy) for px, py in supports]
    a, b, c = fit_ground_plane(height_xy, pts)
    # plane normal n and the body axes: x along the heading in the plane, z = n, y = z cross x
    inv = 1.0 / math.sqrt(1.0 + b * b + c * c)
    nx, ny, nz = -b * inv, -c * inv, inv
    slope = b * cy + c * sy
    inv_x = 1.0 / math.sqrt(1.0 + slope * slope)
    xx, xy_, xz = cy * inv_x, sy * inv_x, slope * inv_x
    yx, yy, yz = ny * xz - nz * xy_, nz * xx - nx * xz, nx * xy_ - ny * xx
    # the base origin sits one radius along the normal from its ground point, so that ground
    # point lies r*n back from (x, y)
    r = wheel_radius
    z = a + b * (x - r * nx) + c * (y - r * ny) + r * nz
    q = _quat_from_axes((xx, xy_, xz), (yx, yy, yz), (nx, ny, nz))
    return z, q, math.acos(max(-1.0, min(1.0, nz))), slope


def _quat_from_axes(ex, ey, ez) -> Quat:
    """Unit quaternion (x, y, z, w) of the rotation whose columns are the body axes."""
    m00, m10, m20 = ex
    m01, m11, m21 = ey
    m02, m12, m22 = ez
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    if m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        return (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    if m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        return ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
    return ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)


def belly_clearance(
    height_xy: Callable[[float, float], float],
    belly: Sequence[tuple[float, float, float]],
    x: float,
    y: float,
    z: float,
    q: Quat,
) -> float:
    """Smallest height [m] of the chassis underside points above the terrain for a base
    origin at (x, y, z) with orientation ``q`` (inf for a rover without a chassis box)."""
    low = math.inf
    for point in belly:
        dx, dy, dz = rotate(q, point)
        gap = z + dz - height_xy(x + dx, y + dy)
        if gap < low:
            low = gap
    return low
