"""Static stability of a rover: how much more tilt it takes to tip it over (no PyBullet).

A rover resting on its wheels and caster tips about an edge of its support polygon (the convex
hull of the ground contacts) once its centre of mass (COM) passes vertically over that edge. The
**stability margin** about an edge is the angle the rover can still roll about it before that
happens (Papadopoulos & Rey's force-angle measure, gravity only): on flat ground it is the
static tip-over angle ``atan(d / h)`` (d: the COM's ground projection to the edge, h: the COM's
height above the ground plane); tilted by theta towards the edge it is ``static - theta``; below
zero the rover is over.

The tilt fault protection (flight rovers stop on tilt: Curiosity's static stability is ~45 deg
and its software stops it above 30 deg, a third in reserve) and the definition of "tipped" (the
COM beyond an edge) both read the margin, per edge, so a rover whose weak direction is
nose-down is protected there and not only by one tilt angle for all directions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from marsbullet.bodies.physics.frames import Quat

# Share of each edge's static tip-over angle held in reserve: Curiosity stops at 30 deg of a
# ~45 deg static stability (a third in reserve).
RESERVE = 1.0 / 3.0


@dataclass(frozen=True)
class Edge:
    """One tip-over edge in the base frame: a point on it, its inward unit normal (in the
    ground plane), and the COM's offsets from it (inward, up)."""

    ax: float
    ay: float
    ux: float  # inward normal, base-frame x
    uy: float
    com_in: float  # [m] COM projection inside the edge (d)
    com_up: float  # [m] COM height above the contact plane (h)

    @property
    def static_angle(self) -> float:
        """[rad] tip-over angle about this edge on level ground."""
        return math.atan2(self.com_in, self.com_up)


def _hull(points: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """Convex hull, counter-clockwise (monotone chain)."""
    pts = sorted(set(points))
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def support_edges(
    supports: Sequence[tuple[float, float]],
    contact_z: float,
    com: tuple[float, float, float],
) -> tuple[Edge, ...]:
    """Tip-over edges of the support polygon of ground contacts at base-frame (x, y) with
    height ``contact_z`` (e.g. minus the wheel radius), for a COM at base-frame ``com``."""
    hull = _hull(supports)
    if len(hull) < 3:
        raise ValueError("a rover needs at least three non-collinear ground supports")
    cx, cy, cz = com
    edges = []
    for i, (ax, ay) in enumerate(hull):
        bx, by = hull[(i + 1) % len(hull)]
        ex, ey = bx - ax, by - ay
        norm = math.hypot(ex, ey)
        ux, uy = -ey / norm, ex / norm  # left of a counter-clockwise edge = inward
        com_in = (cx - ax) * ux + (cy - ay) * uy
        edges.append(Edge(ax, ay, ux, uy, com_in, cz - contact_z))
    return tuple(edges)


def margins(edges: Sequence[Edge], q: Quat) -> list[float]:
    """Stability margin [rad] about every edge for a body orientation ``q`` (x, y, z, w)."""
    x, y, z, w = q
    # world up in the base frame: the third row of the rotation matrix
    upx = 2.0 * (x * z - w * y)
    upy = 2.0 * (y * z + w * x)
    upz = 1.0 - 2.0 * (x * x + y * y)
    out = []
    for e in edges:
        up_in = upx * e.ux + upy * e.uy
        # angle of "up" from the inward normal minus the angle of the COM from it, in the
        # plane across the edge: zero when the COM stands vertically over the edge
        out.append(math.atan2(upz, up_in) - math.atan2(e.com_up, e.com_in))
    return out


def weakest(edges: Sequence[Edge], q: Quat) -> float:
    """Smallest remaining share of an edge's static angle (1 upright on level ground, 0 at the
    tipping point, negative beyond it)."""
    return min(m / e.static_angle for m, e in zip(margins(edges, q), edges, strict=True))
