"""The top (2-D map) view of a trace, drawn with OpenCV and numpy (no matplotlib: speed).

Layout: the map on the left (north up: grid row y = 0 at the bottom), a side panel on the
right with the clock, one line per robot and a small plot (unique data at risk for
exploration, mean distance error for anomaly). Exploration: hazard colours where the team
knows the map, dimmed where nobody does, each robot's known area outlined in its colour.
Anomaly: the field |E| on a log scale, devils as white rings, predictions as crosses.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from marsbullet.brain.events import BASE, EventKind
from marsbullet.video.trace import MODES, Trace

# Hazard levels 1..5 (RGB): sand to dark rock; index 0 unused.
HAZARD_RGB = np.array(
    [[0, 0, 0], [226, 200, 160], [205, 160, 110], [172, 118, 78], [128, 78, 52], [52, 40, 36]],
    np.uint8,
)
ROBOT_RGB = [
    (0, 200, 255),
    (255, 70, 200),
    (60, 230, 60),
    (255, 215, 0),
    (255, 120, 20),
    (140, 140, 255),
    (0, 255, 200),
    (255, 255, 255),
    (200, 90, 255),
    (255, 60, 60),
]
PANEL_BG = (28, 28, 32)
TEXT = (235, 235, 235)
MUTED = (150, 150, 160)
UNKNOWN_DIM = 0.38  # brightness of cells no robot knows yet
FONT = cv2.FONT_HERSHEY_SIMPLEX
AA = cv2.LINE_AA


TRACK_RGB = (120, 230, 255)  # the array's fitted tracks (light blue)


def robot_rgb(k: int) -> tuple[int, int, int]:
    return ROBOT_RGB[k % len(ROBOT_RGB)]


def hazard_image(hazard: np.ndarray) -> np.ndarray:
    """(H, W, 3) RGB colours of a hazard map (row = y), as the 3-D view's texture too."""
    return HAZARD_RGB[np.clip(hazard, 1, 5)]


class TraceClock:
    """Where trace time ``t`` falls between samples: index and interpolation weight."""

    def __init__(self, trace: Trace) -> None:
        self.time = trace["time"].astype(np.float64)
        self.tick = trace["tick"]

    def locate(self, t: float) -> tuple[int, float]:
        i = int(np.searchsorted(self.time, t, side="right")) - 1
        i = min(max(i, 0), self.time.size - 1)
        if i + 1 >= self.time.size:
            return i, 0.0
        span = self.time[i + 1] - self.time[i]
        return i, float(min(max((t - self.time[i]) / span, 0.0), 1.0)) if span > 0 else 0.0

    def tick_at(self, t: float) -> int:
        i, w = self.locate(t)
        if w > 0 and i + 1 < self.tick.size:
            return int(self.tick[i] + math.floor(w * (self.tick[i + 1] - self.tick[i])))
        return int(self.tick[i])


def positions(trace: Trace, i: int, w: float) -> np.ndarray:
    """(N, 3) robot positions at sample ``i`` + ``w`` of the way to the next (trace units)."""
    pos = trace["pos"]
    if w <= 0 or i + 1 >= pos.shape[0]:
        return pos[i].astype(np.float64)
    return (1 - w) * pos[i].astype(np.float64) + w * pos[i + 1].astype(np.float64)


class TopView:
    """Renders frames of ``trace`` at ``size`` (W, H) pixels; call :meth:`frame` with times
    in increasing order (the known-cell state is advanced incrementally)."""

    def __init__(self, trace: Trace, size: tuple[int, int] = (640, 480)) -> None:
        self.trace = trace
        self.size = size
        w, h = size
        self.rows, self.cols = trace.shape
        self.mission = trace.header["mission"]
        self.n = trace.n_robots
        panel = max(120, min(220, w // 4))
        self.scale = max(1e-6, min((w - panel) / self.cols, h / self.rows))
        self.map_w = max(1, round(self.cols * self.scale))
        self.map_h = max(1, round(self.rows * self.scale))
        self.map_x0 = 0
        self.map_y0 = (h - self.map_h) // 2
        self.panel_x0 = self.map_w + 6
        self.clock = TraceClock(trace)
        # trace units -> cells: physics and anomaly traces are in metres
        self.per_cell = 1.0 if trace.header["units"] == "cell" else float(trace.header["cell_size"])
        self.events = trace.events()
        self._ev_ticks = np.array([e.tick for e in self.events], np.int64)
        self.lost: set[int] = set()
        self.meetings: dict[int, int] = {}
        self._ev_next = 0
        self._dirty = True
        self._map_px: np.ndarray | None = None
        self._contours: list[list[np.ndarray]] = [[] for _ in range(self.n)]
        if self.mission == "explore":
            self._init_explore()
        elif self.mission == "anomaly":
            self._init_anomaly()
        else:
            self._cells = hazard_image(trace["hazard"]).copy()
        self._plot = self._plot_background()
        self._blank = np.empty((h, w, 3), np.uint8)
        self._blank[:] = PANEL_BG

    # ------------------------------------------------------------------ geometry
    def px(self, xy: np.ndarray) -> np.ndarray:
        """Trace-unit (x, y) points (..., 2) -> integer pixel (u, v) (north up)."""
        c = np.asarray(xy, np.float64) / self.per_cell
        u = self.map_x0 + c[..., 0] * self.scale
        v = self.map_y0 + (self.rows - c[..., 1]) * self.scale
        return np.stack([u, v], axis=-1).round().astype(np.int32)

    def cell_px(self, flat: int) -> tuple[int, int]:
        x, y = flat % self.cols + 0.5, flat // self.cols + 0.5
        u, v = self.px(np.array([x, y]) * self.per_cell)
        return int(u), int(v)

    # ------------------------------------------------------------------ exploration
    def _init_explore(self) -> None:
        rgb = hazard_image(self.trace["hazard"]).reshape(-1, 3)
        self._bright = rgb.copy()
        self._dim = (rgb * UNKNOWN_DIM).astype(np.uint8)
        self._cells = self._dim.copy()
        self._known = np.zeros((self.n, self.rows * self.cols), bool)
        self._seen_next = 0
        order = np.argsort(self.trace["seen_tick"], kind="stable")
        self._seen = (
            self.trace["seen_tick"][order],
            self.trace["seen_robot"][order].astype(np.int64),
            self.trace["seen_cell"][order].astype(np.int64),
        )
        self._changed = np.zeros(self.n, bool)

    def _advance_known(self, tick: int) -> None:
        ticks, robots, cells = self._seen
        end = int(np.searchsorted(ticks, tick, side="right"))
        if end <= self._seen_next:
            return
        r, c = robots[self._seen_next : end], cells[self._seen_next : end]
        self._known[r, c] = True
        self._cells[c] = self._bright[c]
        self._changed[np.unique(r)] = True
        self._seen_next = end
        self._dirty = True

    def _outlines(self) -> None:
        for k in np.flatnonzero(self._changed):
            mask = self._known[k].reshape(self.rows, self.cols).astype(np.uint8)
            found, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            out = []
            for cnt in found:
                xy = cnt.reshape(-1, 2).astype(np.float64) + 0.5
                out.append(self.px(xy * self.per_cell).reshape(-1, 1, 2))
            self._contours[k] = out
        self._changed[:] = False

    # ------------------------------------------------------------------ anomaly
    def _init_anomaly(self) -> None:
        from marsbullet.fields import DustDevil, make_field

        spec = self.trace.header["field"]
        devils = [
            DustDevil(**{k: (math.inf if v is None else v) for k, v in d.items()})
            for d in spec["devils"]
        ]
        self.field = make_field(spec["kind"], devils, cap=spec["cap"])
        cs = float(self.trace.header["cell_size"])
        xx, yy = np.meshgrid((np.arange(self.cols) + 0.5) * cs, (np.arange(self.rows) + 0.5) * cs)
        z = np.full(xx.shape, float(self.trace.header.get("sensor_height", 0.0)))
        self._points = np.stack([xx, yy, z], axis=-1)
        self._static_field = all(d.vx == 0 and d.vy == 0 and math.isinf(d.lifetime) for d in devils)
        self._field_t: float | None = None
        top = max((abs(float(spec["cap"])),) if spec["cap"] else (1.0,))
        self._log_hi = math.log10(top)
        self._log_lo = self._log_hi - 4.5  # 4.5 decades: 1/r^2 tails stay visible at 50 m
        self._cells = np.zeros((self.rows * self.cols, 3), np.uint8)

    def _field_cells(self, t: float) -> None:
        if self._field_t is not None and (self._static_field or self._field_t == t):
            return
        e = np.abs(self.field.value(self._points, t))
        lg = np.log10(np.maximum(e, 1e-12))
        u8 = (255 * np.clip((lg - self._log_lo) / (self._log_hi - self._log_lo), 0, 1)).astype(
            np.uint8
        )
        bgr = cv2.applyColorMap(u8, cv2.COLORMAP_INFERNO)
        self._cells = bgr[..., ::-1].reshape(-1, 3).copy()
        self._field_t = t
        self._dirty = True

    # ------------------------------------------------------------------ events
    def _advance_events(self, tick: int) -> None:
        end = int(np.searchsorted(self._ev_ticks, tick, side="right"))
        for e in self.events[self._ev_next : end]:
            if e.kind is EventKind.MEETING_AGREED and e.cell is not None:
                self.meetings[e.robot] = e.cell
                if e.partner is not None and e.partner >= 0:
                    self.meetings[e.partner] = e.cell
            elif e.kind in (EventKind.EXCHANGE, EventKind.MEETING_ABORTED, EventKind.LOST):
                self.meetings.pop(e.robot, None)
                if e.partner is not None:
                    self.meetings.pop(e.partner, None)
            if e.kind is EventKind.LOST:
                self.lost.add(e.robot)
        self._ev_next = end

    def _recent(self, tick: int, window: int) -> list:
        lo = int(np.searchsorted(self._ev_ticks, tick - window, side="right"))
        hi = int(np.searchsorted(self._ev_ticks, tick, side="right"))
        return self.events[lo:hi]

    # ------------------------------------------------------------------ plot inset
    def _series(self) -> tuple[np.ndarray, np.ndarray, str] | None:
        t = self.trace["time"].astype(np.float64)
        if self.mission == "explore":
            return t, self.trace["unique"].astype(np.float64), "unique data at risk"
        if self.mission == "anomaly":
            pred, dev = self.trace["pred"], self.trace["devil_pos"]
            err = np.full(t.size, np.nan)
            for i in range(t.size):
                p = pred[i][~np.isnan(pred[i, :, 0])][:, :2]
                d = dev[i][~np.isnan(dev[i, :, 0])]
                if p.size and d.size:
                    dd = np.hypot(p[:, None, 0] - d[None, :, 0], p[:, None, 1] - d[None, :, 1])
                    err[i] = dd.min(axis=1).mean()
            return t, err, "distance error [m]"
        return None

    def _plot_background(self) -> dict | None:
        s = self._series()
        if s is None:
            return None
        w, h = self.size
        x0, x1 = self.panel_x0 + 4, w - 8
        y1 = h - 22
        y0 = max(y1 - 90, int(h * 0.6))
        t, v, title = s
        finite = v[np.isfinite(v)]
        vmax = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
        span = max(float(t[-1] - t[0]), 1e-9)
        u = x0 + (t - t[0]) / span * (x1 - x0)
        vv = y1 - np.nan_to_num(v, nan=0.0) / vmax * (y1 - y0)
        pts = np.stack([u, vv], axis=-1).round().astype(np.int32)
        return {"box": (x0, y0, x1, y1), "pts": pts, "t": t, "title": title, "vmax": vmax}

    def _draw_plot(self, img: np.ndarray, t: float) -> None:
        p = self._plot
        if p is None or p["pts"].shape[0] < 1:
            return
        x0, y0, x1, y1 = p["box"]
        cv2.rectangle(img, (x0, y0), (x1, y1), (60, 60, 68), 1)
        cv2.putText(img, p["title"], (x0, y0 - 6), FONT, 0.38, MUTED, 1, AA)
        cv2.putText(img, f"{p['vmax']:.0f}", (x0 + 2, y0 + 11), FONT, 0.33, MUTED, 1, AA)
        n = int(np.searchsorted(p["t"], t, side="right"))
        cv2.polylines(img, [p["pts"].reshape(-1, 1, 2)], False, (90, 90, 100), 1, AA)
        if n > 1:
            cv2.polylines(img, [p["pts"][:n].reshape(-1, 1, 2)], False, (255, 170, 60), 1, AA)
        span = max(float(p["t"][-1] - p["t"][0]), 1e-9)
        u = round(x0 + (min(t, p["t"][-1]) - p["t"][0]) / span * (x1 - x0))
        cv2.line(img, (u, y0), (u, y1), (200, 200, 200), 1)

    # ------------------------------------------------------------------ frame
    def frame(self, t: float) -> np.ndarray:
        """The RGB frame (H, W, 3) uint8 at trace time ``t``."""
        tr = self.trace
        i, wgt = self.clock.locate(t)
        tick = self.clock.tick_at(t)
        if self.mission == "explore":
            self._advance_known(tick)
        elif self.mission == "anomaly":
            self._field_cells(float(tr["time"][i]))
        self._advance_events(tick)
        if self._dirty or self._map_px is None:
            cells = self._cells.reshape(self.rows, self.cols, 3)[::-1]  # north up
            self._map_px = cv2.resize(
                cells, (self.map_w, self.map_h), interpolation=cv2.INTER_NEAREST
            )
            self._dirty = False
        _w, _h = self.size
        img = self._blank.copy()  # a copy: filling with a tuple costs ~6 ms a frame
        img[self.map_y0 : self.map_y0 + self.map_h, self.map_x0 : self.map_x0 + self.map_w] = (
            self._map_px
        )
        pos = positions(tr, i, wgt)
        uv = self.px(pos[:, :2])
        r = min(7, max(3, round(self.scale * 0.9)))
        if self.mission == "explore":
            self._outlines()
            for k in range(self.n):  # known area: thin outline; trails are drawn thicker
                cv2.polylines(img, self._contours[k], True, robot_rgb(k), 1, cv2.LINE_4)
            self._draw_explore(img, tick, uv, r)
        elif self.mission == "drive":
            path = tr.header.get("path") or []
            if path:
                pts = self.px(np.array(path)).reshape(-1, 1, 2)
                cv2.polylines(img, [pts], False, (255, 255, 255), 1, AA)
        self._draw_trails(img, i, uv)
        if self.mission == "anomaly":
            self._draw_anomaly(img, i, uv, r)
            if "track" in tr:
                self._draw_tracks(img, tick, t, r)
        for k in range(self.n):
            self._draw_robot(img, k, uv[k], float(tr["yaw"][i, k]), r)
        self._draw_panel(img, t, i, tick)
        return img

    def _draw_trails(self, img: np.ndarray, i: int, uv: np.ndarray) -> None:
        lo = max(0, i - 150)
        trail = self.px(self.trace["pos"][lo : i + 1, :, :2].astype(np.float64))
        for k in range(self.n):
            pts = np.concatenate([trail[:, k], uv[k : k + 1]]).reshape(-1, 1, 2)
            cv2.polylines(img, [pts], False, (0, 0, 0), 4, AA)
            cv2.polylines(img, [pts], False, robot_rgb(k), 2, AA)

    def _draw_robot(self, img: np.ndarray, k: int, uv: np.ndarray, yaw: float, r: int) -> None:
        c = (int(uv[0]), int(uv[1]))
        if k in self.lost:
            cv2.drawMarker(img, c, (140, 140, 140), cv2.MARKER_TILTED_CROSS, 2 * r + 4, 2, AA)
            return
        cv2.circle(img, c, r + 1, (0, 0, 0), -1, AA)
        cv2.circle(img, c, r, robot_rgb(k), -1, AA)
        if self.trace.header["body"] == "physics":  # heading tick (grid robots have none)
            tip = (int(c[0] + 2 * r * math.cos(yaw)), int(c[1] - 2 * r * math.sin(yaw)))
            cv2.line(img, c, tip, (0, 0, 0), 2, AA)

    def _draw_explore(self, img: np.ndarray, tick: int, uv: np.ndarray, r: int) -> None:
        hdr = self.trace.header
        bx, by = hdr["base"]
        b = self.cell_px(by * self.cols + bx)
        s = max(4, r + 2)
        if hdr.get("strategy") == "base":
            rng = hdr.get("short_range")
            if rng:
                cv2.circle(img, b, int(rng * self.scale), (255, 255, 255), 1, AA)
        cv2.rectangle(img, (b[0] - s, b[1] - s), (b[0] + s, b[1] + s), (255, 255, 255), -1)
        cv2.rectangle(img, (b[0] - s, b[1] - s), (b[0] + s, b[1] + s), (0, 0, 0), 1)
        for k, cell in self.meetings.items():  # agreed meeting points
            m = self.cell_px(cell)
            cv2.drawMarker(img, m, robot_rgb(k), cv2.MARKER_DIAMOND, 2 * r + 6, 1, AA)
            cv2.line(img, tuple(int(v) for v in uv[k]), m, robot_rgb(k), 1, cv2.LINE_4)
        window = max(2, int(self._ticks_per_frame * 6))
        for e in self._recent(tick, window):
            if e.kind is EventKind.EXCHANGE and e.partner is not None:
                a = tuple(int(v) for v in uv[e.robot])
                p = b if e.partner == BASE else tuple(int(v) for v in uv[e.partner])
                cv2.line(img, a, p, (255, 255, 255), 3, AA)
                cv2.circle(img, a, r + 5, (255, 255, 255), 1, AA)
            elif e.kind is EventKind.BLOCKED and e.cell is not None:
                cv2.drawMarker(img, self.cell_px(e.cell), (255, 40, 40), cv2.MARKER_CROSS, 10, 2)

    _ticks_per_frame = 1.0

    def _draw_anomaly(self, img: np.ndarray, i: int, uv: np.ndarray, r: int) -> None:
        for d in self.trace["devil_pos"][i]:
            if np.isfinite(d[0]):
                c = tuple(int(v) for v in self.px(d.astype(np.float64)))
                cv2.circle(img, c, r + 6, (255, 255, 255), 2, AA)
        array = "track" in self.trace  # the team's tracks are the estimate (_draw_tracks)
        for k, p in enumerate(self.trace["pred"][i]):
            if np.isfinite(p[0]) and not array:
                c = tuple(int(v) for v in self.px(p[:2].astype(np.float64)))
                # an estimate off the map: the line runs to the map's edge, no cross
                inside, a, b = cv2.clipLine(self._map_rect, tuple(int(v) for v in uv[k]), c)
                if inside:
                    cv2.line(img, a, b, robot_rgb(k), 1, AA)
                if self._on_map(c):
                    cv2.drawMarker(img, c, (0, 0, 0), cv2.MARKER_TILTED_CROSS, 2 * r + 8, 4, AA)
                    cv2.drawMarker(img, c, robot_rgb(k), cv2.MARKER_TILTED_CROSS, 2 * r + 6, 2, AA)

    @property
    def _map_rect(self) -> tuple[int, int, int, int]:
        return (self.map_x0, self.map_y0, self.map_w, self.map_h)

    def _on_map(self, c: tuple[int, int]) -> bool:
        return (
            self.map_x0 <= c[0] < self.map_x0 + self.map_w
            and self.map_y0 <= c[1] < self.map_y0 + self.map_h
        )

    def _held_tracks(self, tick: int) -> np.ndarray:
        """The array's tracks the team held at ``tick`` (rows of the trace's ``track``)."""
        when = self.trace["track_ticks"]
        held = (when[:, 0] <= tick) & ((when[:, 1] < 0) | (when[:, 1] > tick))
        return self.trace["track"][held]

    def _draw_tracks(self, img: np.ndarray, tick: int, t: float, r: int) -> None:
        """The array: its posts (squares), each fitted track over its window (at most a
        minute either side of its reference time) and, while the track's devil exists, where
        the fit puts it now (a cross)."""
        for x, y in self.trace["posts"]:
            c = tuple(int(v) for v in self.px(np.array([x, y], np.float64)))
            cv2.rectangle(img, (c[0] - r, c[1] - r), (c[0] + r, c[1] + r), (255, 255, 255), 1)
        for x, y, vx, vy, t_ref, t_on, t_off, _s in self._held_tracks(tick):
            a, b = max(t_on, t_ref - 60.0), min(t_off, t_ref + 60.0)
            ends = np.array([[x + vx * (u - t_ref), y + vy * (u - t_ref)] for u in (a, b)])
            inside, p, q = cv2.clipLine(
                self._map_rect, *(tuple(int(v) for v in e) for e in self.px(ends))
            )
            if inside:
                cv2.line(img, p, q, (0, 0, 0), 4, AA)
                cv2.line(img, p, q, TRACK_RGB, 2, AA)
            now = self.px(np.array([x + vx * (t - t_ref), y + vy * (t - t_ref)]))
            c = tuple(int(v) for v in now)
            if t_on <= t <= t_off and self._on_map(c):
                cv2.drawMarker(img, c, (0, 0, 0), cv2.MARKER_TILTED_CROSS, 2 * r + 8, 4, AA)
                cv2.drawMarker(img, c, TRACK_RGB, cv2.MARKER_TILTED_CROSS, 2 * r + 6, 2, AA)

    def _draw_panel(self, img: np.ndarray, t: float, i: int, tick: int) -> None:
        hdr = self.trace.header
        x, y = self.panel_x0, 18
        title = f"{hdr['mission']} / {hdr['body']}"
        cv2.putText(img, title, (x, y), FONT, 0.45, TEXT, 1, AA)
        y += 18
        if hdr.get("strategy"):
            cv2.putText(img, hdr["strategy"], (x, y), FONT, 0.4, MUTED, 1, AA)
            y += 16
        clock = f"tick {tick}" if hdr["time_unit"] == "tick" else f"t = {t:,.0f} s  tick {tick}"
        cv2.putText(img, clock, (x, y), FONT, 0.4, TEXT, 1, AA)
        y += 22
        tr = self.trace
        for k in range(min(self.n, 10)):
            cv2.circle(img, (x + 5, y - 4), 5, robot_rgb(k), -1, AA)
            if self.mission == "explore":
                mode = "lost" if k in self.lost else MODES[int(tr["mode"][i, k])]
                label = f"R{k} {mode.replace('_', ' ')} {int(tr['known'][i, k])}"
            elif self.mission == "anomaly" and "track" in tr:
                label = f"R{k} listening"  # the array: the team fits, no robot estimates
            elif self.mission == "anomaly":
                p = tr["pred"][i, k]
                label = f"R{k} " + ("no estimate" if np.isnan(p[0]) else "estimating")
            else:
                label = f"R{k}" + (" lost" if k in self.lost else "")
            cv2.putText(img, label, (x + 14, y), FONT, 0.38, TEXT, 1, AA)
            y += 16
        if self.mission == "anomaly" and "track" in tr:
            n = len(self._held_tracks(tick))
            line = f"array: {n} track{'s' * (n != 1)} fitted"
            cv2.putText(img, line, (x, y + 4), FONT, 0.38, TRACK_RGB, 1, AA)
            y += 16
        if self.mission == "anomaly":
            lo, hi = self._log_lo, self._log_hi
            legend = f"|E| 1e{lo:.1f}..1e{hi:.1f} V/m (log)"
            cv2.putText(img, legend, (x, y + 6), FONT, 0.33, MUTED, 1, AA)
        self._draw_plot(img, t)
