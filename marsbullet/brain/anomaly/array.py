"""The array: a team strategy for passing devils. Rovers drive to a formation, park and listen.

Each robot drives (one neighbour move per step, the body's moves) to its post of a formation
about the array's centre (:func:`formation_posts`: a line across the expected wind, a
triangle, or a spread grid), then stays there (the move ``(0, 0)``). Readings taken at a post
are a standing mill's time series; the team watches every mill's 5-s means for departures from
its baseline, and when an event (one or more mills departing) has been quiet for ``quiet_s``
seconds it fits the event's window with :class:`~marsbullet.brain.anomaly.passes.PassFitter`
(every mill's readings, K tracks by BIC) and keeps the tracks. With ``join`` a track of one
event that continues a track of the event before (the same devil, living longer than an
event: :class:`~marsbullet.brain.anomaly.joining.TrackJoin`) is fused with it into one track.
With ``reform`` > 0, after an event whose fit kept a track the formation moves ``reform`` m
along that track's heading (downwind: devils travel with the wind) and the robots drive to the
moved posts and park again. The team's prediction at a step is the newest track, extrapolated
to the step's time.

The same decide / observe / predict calls as :class:`~marsbullet.brain.anomaly.team.AnomalyTeam`,
so the episode loop drives either.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from marsbullet.brain.anomaly.extended import Prediction
from marsbullet.brain.anomaly.joining import TrackJoin, fuse
from marsbullet.brain.anomaly.passes import PassFitter, Series, Source, noise_level
from marsbullet.brain.anomaly.policy import NEIGHBOURS

FORMATIONS = ("line", "triangle", "grid")


def formation_posts(
    formation: str, n: int, centre: Sequence[float], spacing: float, wind_deg: float = 0.0
) -> np.ndarray:
    """(n, 2) posts [m] of ``n`` robots about ``centre``, ``spacing`` m apart.

    * ``line``: evenly along a line through the centre, across the wind (perpendicular to
      ``wind_deg``, the direction devils travel);
    * ``triangle``: the vertices of an equilateral triangle of side 2·spacing, then the
      midpoints of its sides, then its centre (5 robots: 3 vertices and 2 midpoints);
    * ``grid``: a square lattice of ceil(sqrt n) columns, corners first, then the centre, then
      the rest nearest the centre (5 robots: the four corners and the centre), turned to the wind.
    """
    if formation not in FORMATIONS:
        raise ValueError(f"unknown formation {formation!r}; known: {', '.join(FORMATIONS)}")
    a = math.radians(wind_deg)
    u = np.array([math.cos(a), math.sin(a)])  # along the wind
    v = np.array([-u[1], u[0]])  # across it
    c = np.asarray(centre, float)
    if n == 1:
        return c[None, :].copy()
    if formation == "line":
        offs = (np.arange(n) - (n - 1) / 2.0) * spacing
        return c + offs[:, None] * v
    if formation == "triangle":
        side = 2.0 * spacing
        r = side / math.sqrt(3.0)
        verts = [c + r * (math.cos(t) * u + math.sin(t) * v) for t in np.radians([0, 120, 240])]
        mids = [(verts[i] + verts[(i + 1) % 3]) / 2 for i in range(3)]
        pts = [*verts, *mids, c]
        if n > len(pts):
            raise ValueError(f"a triangle holds at most {len(pts)} robots, got {n}")
        return np.array(pts[:n])
    m = math.ceil(math.sqrt(n))
    ij = [(i, j) for j in range(m) for i in range(m)]
    half = (m - 1) / 2.0
    corners = [(0, 0), (m - 1, 0), (m - 1, m - 1), (0, m - 1)]
    mid = [(round(half), round(half))] if m % 2 else []
    rest = sorted(
        (p for p in ij if p not in corners and p not in mid),
        key=lambda p: ((p[0] - half) ** 2 + (p[1] - half) ** 2, p[1], p[0]),
    )
    order = [*corners, *mid, *rest][:n]
    return np.array([c + ((i - half) * u + (j - half) * v) * spacing for i, j in order])


def _sorted_median(values: list[float]) -> float:
    """The median of an ascending list (as numpy's: the mean of the middle two if even)."""
    n = len(values)
    mid = n // 2
    return float(values[mid]) if n % 2 else (values[mid - 1] + values[mid]) / 2.0


@dataclass
class _Event:
    t_open: float
    t_last: float


class ArrayTeam:
    """``len(posts)`` robots that drive to their posts and listen; tracks from the pass fit."""

    def __init__(
        self,
        posts: np.ndarray,
        fitter: PassFitter,
        cell_size: float = 1.0,
        threshold: float = 8.0,
        min_amplitude: float = 5.0,
        quiet_s: float = 30.0,
        pad_s: float = 60.0,
        max_event_s: float = 900.0,
        max_speed: float | None = None,
        max_sigma: float | None = None,
        join: TrackJoin | None = None,
        reform: float = 0.0,
        site: tuple[float, float] | None = None,
    ) -> None:
        self.posts = np.asarray(posts, float).reshape(-1, 2)
        self.first_posts = self.posts.copy()  # where the formation first stood
        self.n = len(self.posts)
        self.fitter, self.cell_size = fitter, cell_size
        self.threshold, self.min_amplitude = threshold, min_amplitude
        self.quiet_s, self.pad_s, self.max_event_s = quiet_s, pad_s, max_event_s
        self.max_speed, self.max_sigma = max_speed, max_sigma
        self.join = join
        # re-forming downwind: how far [m], inside which site (w, h) [m], and every move made
        self.reform, self.site = reform, site
        self.reforms: list[dict] = []
        # the tracks the last fitted event gave (the end of self.tracks) and its window's end
        self._last_event: tuple[int, float] = (0, -math.inf)
        self.share = True  # one array: every mill's series goes into every fit
        self.post_cells = [self._cell(x, y) for x, y in self.posts]
        self._rows: list[list[tuple[float, float, float, float]]] = [[] for _ in range(self.n)]
        self._chunks: list[list[np.ndarray]] = [[] for _ in range(self.n)]  # (m, 4) per step
        # each mill's quiet steps' medians and noise levels, kept sorted (a sol has thousands)
        self._quiet_medians: list[list[float]] = [[] for _ in range(self.n)]
        self._quiet_noise: list[list[float]] = [[] for _ in range(self.n)]
        self._at_post: tuple[int, float, float, bool] | None = None
        self._event: _Event | None = None
        self.tracks: list[Source] = []
        self.fits: list[dict] = []  # per fitted event: window, K, BICs
        self._now = 0.0

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        return (math.floor(x / self.cell_size), math.floor(y / self.cell_size))

    # ------------------------------------------------------------------ team protocol
    def decide(
        self,
        robot: int,
        x: float,
        y: float,
        allowed: Sequence[tuple[int, int]],
        rng: np.random.Generator,
    ) -> tuple[int, int]:
        """Towards the post (the allowed neighbour nearest in angle); ``(0, 0)`` once there."""
        cx, cy = self._cell(x, y)
        tx, ty = self.post_cells[robot]
        if (cx, cy) == (tx, ty):
            return (0, 0)
        want = (int(np.sign(tx - cx)), int(np.sign(ty - cy)))
        if want in allowed:
            return want
        heading = math.atan2(ty - cy, tx - cx)
        pool = list(allowed) or list(NEIGHBOURS)
        return min(
            pool,
            key=lambda o: abs(
                (math.atan2(o[1], o[0]) - heading + math.pi) % (2 * math.pi) - math.pi
            ),
        )

    def parked(self, robot: int, x: float, y: float) -> bool:
        return self._cell(x, y) == self.post_cells[robot]

    def observe(self, robot: int, x: float, y: float, t: float, value: float, step: int) -> None:
        """A reading; only those taken at the robot's post enter the array's series."""
        if t > self._now:
            self._now = t
        last = self._at_post  # a listening step's readings share one position: ask once
        if last is None or last[:3] != (robot, x, y):
            last = self._at_post = (robot, x, y, self.parked(robot, x, y))
        if last[3]:
            self._rows[robot].append((x, y, t, value))

    def predict(self) -> list[Prediction]:
        active = False
        for k in range(self.n):
            rows, self._rows[k] = self._rows[k], []
            if not rows:
                continue
            chunk = np.array(rows)
            self._chunks[k].append(chunk)
            active |= self._departs(k, chunk)
        t = self._now
        ev = self._event
        if active:
            if ev is None:
                self._event = _Event(t, t)
            else:
                ev.t_last = t
            ev = self._event
            if ev is not None and t - ev.t_open >= self.max_event_s:
                self._close(t)
        elif ev is not None and t - ev.t_last >= self.quiet_s:
            self._close(t)
        if not self.tracks:
            return [Prediction() for _ in range(self.n)]
        src = self.tracks[-1]
        x, y = src.position(t)
        pred = Prediction(float(x), float(y), src.strength)
        return [pred] * self.n

    def finish(self) -> None:
        """Fit an event still open at the end of the run."""
        self.predict()
        if self._event is not None:
            self._close(self._now)

    # ------------------------------------------------------------------ detection
    def _departs(self, k: int, chunk: np.ndarray) -> bool:
        """Does this step's mean of mill ``k`` depart from its quiet baseline? A quiet step
        joins the baseline (median of quiet steps' medians) and the noise estimate."""
        v = chunk[:, 3]
        if len(v) < 10:  # the reading on arrival: too few to judge or to learn from
            return False
        med = float(np.median(v))
        noise = noise_level(v) if len(v) >= 3 else 0.0
        if len(self._quiet_medians[k]) < 3:  # learning the baseline first
            bisect.insort(self._quiet_medians[k], med)
            bisect.insort(self._quiet_noise[k], noise)
            return False
        base = _sorted_median(self._quiet_medians[k])
        sigma = _sorted_median(self._quiet_noise[k])
        floor = max(self.threshold * sigma / math.sqrt(len(v)), self.min_amplitude)
        if abs(float(np.mean(v)) - base) > floor:
            return True
        bisect.insort(self._quiet_medians[k], med)
        bisect.insort(self._quiet_noise[k], noise)
        return False

    def _window(self, t0: float, t1: float) -> Series:
        xy, tt, vv, mm = [], [], [], []
        for k in range(self.n):
            for c in self._chunks[k]:
                if c[-1, 2] < t0 or c[0, 2] > t1:
                    continue
                sel = (c[:, 2] >= t0) & (c[:, 2] <= t1)
                xy.append(c[sel, :2])
                tt.append(c[sel, 2])
                vv.append(c[sel, 3])
                mm.append(np.full(int(sel.sum()), k))
        if not tt:
            return Series.of(np.zeros((0, 2)), [], [], [])
        return Series.of(
            np.concatenate(xy), np.concatenate(tt), np.concatenate(vv), np.concatenate(mm)
        )

    def _close(self, t: float) -> None:
        ev, self._event = self._event, None
        if ev is None:
            return
        t0, t1 = ev.t_open - self.pad_s, t
        series = self._window(t0, t1)
        if len(series.mills) < 3:  # fewer than 3 mills cannot fix a track
            self._last_event = (0, t1)
            return
        sel = self.fitter.fit(series)
        if sel.best is None:
            self._last_event = (0, t1)
            return
        centre = self.posts.mean(0)
        found = [s for s in sel.best.sources if t0 <= s.closest_approach(centre) <= t1]
        kept = [s for s in found if self._plausible(s, centre)]
        fit = {"t0": t0, "t1": t1, "k": sel.best.k, "kept": len(kept), "bic": sel.bics}
        if self.max_speed is not None or self.max_sigma is not None:
            fit["implausible"] = len(found) - len(kept)
        if self.join is not None:
            fit["joined"] = self._join(kept, t0, t1)
        else:
            self.tracks.extend(kept)
        self.fits.append(fit)
        if self.reform > 0 and kept:
            # the pass nearest the array is the best-fixed heading of the wind
            near = min(
                kept,
                key=lambda s: float(np.hypot(*(s.position(s.closest_approach(centre)) - centre))),
            )
            self._reform(t, near.heading_deg)

    def _reform(self, t: float, heading_deg: float) -> None:
        """Move every post ``reform`` m along ``heading_deg`` (less if the site's edge is
        nearer: the formation stays whole on the site); the robots drive there and re-park."""
        a = math.radians(heading_deg)
        shift = self.reform * np.array([math.cos(a), math.sin(a)])
        frac = 1.0
        if self.site is not None:  # the largest part of the shift that keeps every post inside
            hi = np.asarray(self.site, float) - 0.5 * self.cell_size
            lo = np.full(2, 0.5 * self.cell_size)
            for axis in range(2):
                d = shift[axis]
                if abs(d) < 1e-9:  # cos(90 deg) is 6e-17, not 0: no limit along this axis
                    continue
                if d > 0:
                    frac = min(frac, float(np.min((hi[axis] - self.posts[:, axis]) / d)))
                elif d < 0:
                    frac = min(frac, float(np.min((lo[axis] - self.posts[:, axis]) / d)))
            frac = max(frac, 0.0)
        moved = frac * shift
        if not np.any(np.abs(moved) >= self.cell_size / 2):  # under half a cell: stay
            return
        self.posts = self.posts + moved
        self.post_cells = [self._cell(x, y) for x, y in self.posts]
        self._at_post = None  # a robot's cell no longer says it is parked
        c = self.posts.mean(0)
        self.reforms.append(
            {"t": t, "heading_deg": heading_deg, "centre": [float(c[0]), float(c[1])]}
        )

    def _join(self, kept: list[Source], t0: float, t1: float) -> int:
        """Append this event's tracks, each fused with the previous event's track of the same
        devil (:class:`TrackJoin`), which it replaces; returns how many were joined."""
        n_last, t1_last = self._last_event
        last = self.tracks[len(self.tracks) - n_last :] if n_last else []
        # the boundary: the middle of the two windows' overlap (or of the gap between them)
        pairs = dict((j, i) for i, j in self.join.pairs(last, kept, (t1_last + t0) / 2.0))
        merged = [fuse(last[pairs[j]], s) if j in pairs else s for j, s in enumerate(kept)]
        gone = {pairs[j] for j in pairs}
        self.tracks[len(self.tracks) - n_last :] = [s for i, s in enumerate(last) if i not in gone]
        self.tracks.extend(merged)  # the newest event's tracks last: predict() uses them
        self._last_event = (len(merged), t1)
        return len(pairs)

    def _plausible(self, s: Source, centre: np.ndarray) -> bool:
        """A track a devil can make: no faster than ``max_speed`` m/s, its position at closest
        approach known to ``max_sigma`` m (the larger axis of its 1-sigma ellipse)."""
        if self.max_speed is not None and s.speed > self.max_speed:
            return False
        if self.max_sigma is not None:
            cov = s.position_cov(s.closest_approach(centre))
            major = math.sqrt(max(float(np.linalg.eigvalsh(cov)[-1]), 0.0))
            if not major <= self.max_sigma:
                return False
        return True
