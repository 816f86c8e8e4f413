"""Differential-drive control: (v, omega) -> wheel speeds, limits, pure pursuit, watchdogs.

Layered like HighwayEnv's controllers: a route (waypoints in world metres) -> a pure-pursuit
steering law -> rate-limited (v, omega) -> wheel angular velocities from the URDF's wheel
radius and track. No PyBullet here: everything is plain arithmetic on poses, so it is tested
without a world. Gains are named with their units.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from marsbullet.bodies.physics.frames import Pose, wrap_angle

# --- limits (prototype rovers drive 0.1-0.3 m/s) ---------------------------------
MAX_SPEED = 0.2  # [m/s]
MAX_ACCEL = 0.25  # [m/s^2] (docs/physics.md: atan(a / g) on Mars is 3.9 deg of the reserve)
MAX_TURN_RATE = 0.8  # [rad/s]
MAX_TURN_ACCEL = 3.0  # [rad/s^2]
# --- pure pursuit --------------------------------------------------------------------------
LOOKAHEAD = 0.6  # [m] carrot distance along the path
TURN_IN_PLACE = math.radians(60.0)  # [rad] heading error above which the rover spins first
K_TURN = 2.0  # [1/s] omega per rad of heading error when turning in place
K_APPROACH = 0.8  # [1/s] speed per metre left to the goal (slows down for arrival)
MIN_APPROACH_SPEED = 0.04  # [m/s] so the last centimetres do not take forever
ARRIVAL_TOLERANCE = 0.2  # [m] distance to the final waypoint that counts as arrived
# --- watchdogs ------------------------------------------------------------------------------
STUCK_TIME = 15.0  # [s] without STUCK_PROGRESS of progress along the path -> stuck
STUCK_PROGRESS = 0.10  # [m]
# Stuck on the terrain (no progress) or stopped by the tilt limit: reverse out along the
# rover's own track (Rover.recover) before driving on, as an operator would. A rover
# high-centred on a level-4 rock or nosed into a boulder cannot turn on the spot or drive
# forward, but backs out of it (measured on a stranded pose: forward 0.04 m, reverse 1.26 m).
RECOVER_SPEED = 0.15  # [m/s]
RECOVER_DISTANCE = 0.8  # [m] backed off, or
RECOVER_TIME = 8.0  # [s] at most
# Tipped = really over: the centre of mass beyond an edge of the support polygon
# (terrain.traversability.Stability) held this long (a wheel dropping off a bump is not a tip).
# Tilt fault protection stops a rover whose margin about an edge fell below RESERVE of its
# static angle for TILT_HOLD.
TIP_HOLD = 0.5  # [s]
# Share of each edge's static tip angle held in reserve: Curiosity stops at 30 deg of a ~45 deg
# static stability (a third in reserve).
RESERVE = 1.0 / 3.0
#: A recovery goes on below the reserve (it drives back over ground the rover crossed), but
#: stops when its margin falls this far (share of the static angle) below where it started or
#: below the reserve, whichever is lower: a reverse that tilts the rover further is going wrong.
RECOVER_TILT_SLACK = 0.1
TILT_HOLD = 0.1  # [s] one control period: at 0.2 m/s a longer hold lets the tilt grow by ~2 deg


class RoverStatus(StrEnum):
    """What a rover is doing; a ``str`` too, so ``status == "arrived"`` and JSON keep working."""

    IDLE = "idle"
    DRIVING = "driving"
    ARRIVED = "arrived"
    STUCK = "stuck"
    TIPPED = "tipped"
    FELL = "fell_through_terrain"  # a simulation error (tunnelling), never counted as a tip


IDLE, DRIVING, ARRIVED, STUCK, TIPPED, FELL = RoverStatus
LOST = (TIPPED, FELL)  # statuses of a rover out for good
STATUSES = tuple(RoverStatus)


@dataclass(frozen=True)
class DriveLimits:
    max_speed: float = MAX_SPEED  # [m/s]
    max_accel: float = MAX_ACCEL  # [m/s^2]
    max_turn_rate: float = MAX_TURN_RATE  # [rad/s]
    max_turn_accel: float = MAX_TURN_ACCEL  # [rad/s^2]


@dataclass(frozen=True)
class FollowerGains:
    lookahead: float = LOOKAHEAD  # [m]
    turn_in_place: float = TURN_IN_PLACE  # [rad]
    k_turn: float = K_TURN  # [1/s]
    k_approach: float = K_APPROACH  # [1/s]
    min_approach_speed: float = MIN_APPROACH_SPEED  # [m/s]
    arrival_tolerance: float = ARRIVAL_TOLERANCE  # [m]
    stuck_time: float = STUCK_TIME  # [s]
    stuck_progress: float = STUCK_PROGRESS  # [m]
    tip_hold: float = TIP_HOLD  # [s]
    tilt_hold: float = TILT_HOLD  # [s]


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class DiffDrive:
    """Rate-limited (v, omega) -> (left, right) wheel angular velocity [rad/s]."""

    def __init__(
        self, wheel_radius: float, track: float, max_wheel_speed: float, limits: DriveLimits
    ) -> None:
        self.r = wheel_radius
        self.b = track
        self.max_wheel = max_wheel_speed
        self.limits = limits
        self.v = 0.0  # last commanded [m/s]
        self.w = 0.0  # last commanded [rad/s]

    def reset(self) -> None:
        self.v = self.w = 0.0

    def wheel_speeds(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Apply speed, turn-rate, acceleration and wheel-speed limits; return wheel rates."""
        lim = self.limits
        v = _clip(v, -lim.max_speed, lim.max_speed)
        w = _clip(w, -lim.max_turn_rate, lim.max_turn_rate)
        dv, dw = lim.max_accel * dt, lim.max_turn_accel * dt
        v = _clip(v, self.v - dv, self.v + dv)
        w = _clip(w, self.w - dw, self.w + dw)
        left = (v - 0.5 * w * self.b) / self.r
        right = (v + 0.5 * w * self.b) / self.r
        peak = max(abs(left), abs(right))
        if peak > self.max_wheel:  # scale both wheels: keeps the path curvature
            s = self.max_wheel / peak
            left, right, v, w = left * s, right * s, v * s, w * s
        self.v, self.w = v, w
        return left, right


class PurePursuit:
    """Pure-pursuit path follower over world-metre waypoints, with arrival and progress."""

    def __init__(self, gains: FollowerGains, max_speed: float) -> None:
        self.g = gains
        self.max_speed = max_speed
        self.path: list[tuple[float, float]] = []
        self._cum: list[float] = []
        self.seg = 0
        self.last_remaining = math.inf  # [m] path left at the last command()

    def set_path(self, start: tuple[float, float], waypoints: Sequence[Sequence[float]]) -> None:
        pts = [(float(start[0]), float(start[1]))]
        pts += [(float(p[0]), float(p[1])) for p in waypoints]
        self.path, self.seg = pts, 0
        self.last_remaining = math.inf
        self._cum = [0.0]
        for (ax, ay), (bx, by) in itertools.pairwise(pts):
            self._cum.append(self._cum[-1] + math.hypot(bx - ax, by - ay))

    @property
    def goal(self) -> tuple[float, float]:
        return self.path[-1]

    def _project(self, x: float, y: float) -> tuple[int, float]:
        """Nearest (segment, fraction) from the current segment onward (never backwards)."""
        best = (self.seg, 0.0, math.inf)
        last = len(self.path) - 2
        for i in range(self.seg, min(last, self.seg + 3) + 1):
            (ax, ay), (bx, by) = self.path[i], self.path[i + 1]
            dx, dy = bx - ax, by - ay
            ll = dx * dx + dy * dy
            f = 0.0 if ll == 0 else _clip(((x - ax) * dx + (y - ay) * dy) / ll, 0.0, 1.0)
            d = math.hypot(ax + f * dx - x, ay + f * dy - y)
            if d < best[2] - 1e-12:
                best = (i, f, d)
        return best[0], best[1]

    def _point_at(self, s: float) -> tuple[float, float]:
        s = _clip(s, 0.0, self._cum[-1])
        i = self.seg
        while i < len(self.path) - 2 and self._cum[i + 1] < s:
            i += 1
        seg_len = self._cum[i + 1] - self._cum[i]
        f = 0.0 if seg_len == 0 else (s - self._cum[i]) / seg_len
        (ax, ay), (bx, by) = self.path[i], self.path[i + 1]
        return (ax + f * (bx - ax), ay + f * (by - ay))

    def remaining(self, pose: Pose) -> float:
        """Path length [m] still to go (progress measure for the stuck watchdog)."""
        i, f = self._project(pose.x, pose.y)
        s = self._cum[i] + f * (self._cum[i + 1] - self._cum[i])
        px, py = self._point_at(s)
        return self._cum[-1] - s + math.hypot(px - pose.x, py - pose.y)

    def command(self, pose: Pose) -> tuple[float, float, bool]:
        """(v, omega, arrived) for the current pose."""
        gx, gy = self.goal
        dist_goal = math.hypot(gx - pose.x, gy - pose.y)
        self.seg, f = self._project(pose.x, pose.y)
        if dist_goal <= self.g.arrival_tolerance and self.seg == len(self.path) - 2:
            self.last_remaining = dist_goal
            return 0.0, 0.0, True
        s = self._cum[self.seg] + f * (self._cum[self.seg + 1] - self._cum[self.seg])
        px, py = self._point_at(s)
        self.last_remaining = self._cum[-1] - s + math.hypot(px - pose.x, py - pose.y)
        lx, ly = self._point_at(s + self.g.lookahead)
        if self._cum[-1] - s < self.g.lookahead:
            lx, ly = gx, gy
        alpha = wrap_angle(math.atan2(ly - pose.y, lx - pose.x) - pose.yaw)
        if abs(alpha) > self.g.turn_in_place:
            return 0.0, self.g.k_turn * alpha, False
        ld = max(math.hypot(lx - pose.x, ly - pose.y), 1e-6)
        curvature = 2.0 * math.sin(alpha) / ld
        v = min(self.max_speed, max(self.g.min_approach_speed, self.g.k_approach * dist_goal))
        return v, v * curvature, False


class Watchdog:
    """Stuck (no path progress for ``stuck_time``); tipped (stability margin below zero held
    ``tip_hold``) and the tilt limit (margin below the reserve held ``tilt_hold``)."""

    def __init__(self, gains: FollowerGains) -> None:
        self.g = gains
        self.t_over: float | None = None
        self.t_tilted: float | None = None
        self.reset(0.0, math.inf)

    def reset(self, t: float, remaining: float) -> None:
        self.best = remaining
        self.t_progress = t

    def tipped(self, t: float, share: float) -> bool:
        """``share``: the weakest edge's remaining share of its static tip angle."""
        if share >= 0.0:
            self.t_over = None
            return False
        if self.t_over is None:
            self.t_over = t
        return t - self.t_over >= self.g.tip_hold - 1e-9  # times are step multiples

    def tilt_limit(self, t: float, share: float, reserve: float) -> bool:
        if share >= reserve:
            self.t_tilted = None
            return False
        if self.t_tilted is None:
            self.t_tilted = t
        return t - self.t_tilted >= self.g.tilt_hold - 1e-9

    def stuck(self, t: float, remaining: float) -> bool:
        if remaining < self.best - self.g.stuck_progress:
            self.best, self.t_progress = remaining, t
        return t - self.t_progress >= self.g.stuck_time
