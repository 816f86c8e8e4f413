"""Run traces: what a renderer needs to redraw a run, and nothing it can recompute.

A trace is one compressed ``.npz``. ``header`` holds a small JSON object (uint8 bytes); every
other entry is a numpy array. One *sample* is taken at the start and after every episode tick
(``every`` = 1) or every ``every`` ticks, plus the last tick:

=================  ==================  =====================================================
key                dtype, shape        meaning
=================  ==================  =====================================================
``tick``           int32 (T,)          episode tick of each sample (0 = after start)
``time``           float32 (T,)        trace time of each sample (``header.time_unit``)
``pos``            float32 (T, N, 3)   robot x, y, z (``header.units``: "cell" or "m")
``quat``           float16 (T, N, 4)   physics only: orientation quaternion (x, y, z, w)
``yaw``            float16 (T, N)      heading [rad]
``mode``           int8 (T, N)         index into ``header.modes`` (exploration)
``target``         int32 (T, N)        flat target cell, -1 none (exploration)
``known``          int32 (T, N)        known-cell count per robot (exploration)
``unique``         float32 (T,)        mean unique data per robot (exploration)
``seen_robot``     int8 (S,)           sparse first-seen ticks: robot ...
``seen_cell``      int32 (S,)          ... learned of flat cell ...
``seen_tick``      int32 (S,)          ... at this tick (by sensing or an exchange)
``ev_*``           (E,)                events: tick, kind (index into ``header.event_kinds``),
                                       robot, partner (-1 base, -2 none), cell (-1), value
``hazard``         uint8 (H, W)        hazard levels 1..5 (row = y)
``heights``        float16 (H, W)      physics: terrain height [m] at cell centres
``devil_pos``      float32 (T, D, 2)   anomaly: devil axis positions [m] (NaN: inactive)
``pred``           float32 (T, N, 3)   anomaly: each robot's prediction x, y, strength (NaN)
=================  ==================  =====================================================

Writing a trace only reads the episode (brain queries, body poses, PyBullet state queries):
the run's record is the same with and without it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.brain.events import BASE, Event, EventKind
from marsbullet.core.paths import atomic_output
from marsbullet.episode.loop import Episode, Hook, Outcome

FORMAT = "marsbullet-trace"
VERSION = 1
# new modes go at the end: a trace's mode numbers index this list (saved in its header)
MODES = ("explore", "to_base", "to_meeting", "lost", "stranded", "exchanging")
EVENT_KINDS = tuple(k.value for k in EventKind if k is not EventKind.PREDICTION)
NO_PARTNER = -2


class TraceWriter(Hook):
    """Records a trace of an ``explore``, ``anomaly`` or ``drive`` episode (grid or physics).

    ``every``: ticks between samples (1 = every brain tick; on the physics exploration body a
    tick is the time to cross one cell, ~100 control periods, so renderers interpolate).
    Call :meth:`save` after the run (or pass ``path`` to save at ``on_end``).
    """

    def __init__(self, path: str | Path | None = None, every: int = 1) -> None:
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        self.path = None if path is None else Path(path)
        self.every = every
        self.header: dict[str, Any] = {}
        self.static: dict[str, np.ndarray] = {}
        self._ticks: list[int] = []
        self._time: list[float] = []
        self._pos: list[Any] = []
        self._quat: list[Any] = []
        self._yaw: list[Any] = []
        self._mode: list[list[int]] = []
        self._target: list[list[int]] = []
        self._known: list[list[int]] = []
        self._unique: list[float] = []
        self._devils: list[Any] = []
        self._pred: list[Any] = []
        self._events: list[Event] = []
        self._seen: list[np.ndarray] = []  # per robot: first-seen tick per cell (-1)
        # an array team's fitted tracks: each version of the team's list, with the ticks it
        # held (a track joined across events replaces its earlier member)
        self._team: Any = None
        self._held: dict[int, tuple[Any, int]] = {}  # id -> (Source held now, its row)
        self._track_rows: list[list[float]] = []
        self._track_ticks: list[list[int]] = []  # [first tick held, tick replaced or -1]
        self._last = -1

    # ------------------------------------------------------------------ hook points
    def on_start(self, episode: Episode) -> None:
        mission = getattr(episode, "mission", None)
        if mission == "explore":
            self._start_explore(episode)
        elif mission == "anomaly":
            self._start_anomaly(episode)
        elif mission == "drive":
            self._start_drive(episode)
        else:
            raise TypeError(f"TraceWriter does not know the {mission!r} mission")
        self.header.update(format=FORMAT, version=VERSION, every=self.every, modes=list(MODES))
        self.header["event_kinds"] = list(EVENT_KINDS)
        self._sample(episode, 0)

    def after_tick(self, episode: Episode, tick: int) -> None:
        if tick % self.every == 0:
            self._sample(episode, tick)

    def on_event(self, episode: Episode, event: Event) -> None:
        if event.kind is not EventKind.PREDICTION:
            self._events.append(event)

    def on_end(self, episode: Episode, outcome: Outcome) -> None:
        if self._last != outcome.ticks:
            self._sample(episode, outcome.ticks)
        self.header["ticks"] = outcome.ticks
        self.header["termination"] = outcome.termination.value
        if self.path is not None:
            self.save(self.path)

    # ------------------------------------------------------------------ per mission
    def _start_explore(self, ep: Any) -> None:
        brain, body = ep.brain, ep.body
        h, w = brain.shape
        world = getattr(body, "world", None)
        self._physics = world is not None
        terrain = world.terrain if world is not None else getattr(ep, "terrain", None)
        if terrain is not None:
            hazard = terrain.hazard
        else:  # no terrain handed over: passable / impassable from the brain
            hazard = np.where(brain.passable.reshape(h, w), 1, 5)
        self.static["hazard"] = np.asarray(hazard, np.uint8)
        base = body.base_cell
        self.header.update(
            mission="explore",
            body="physics" if self._physics else "grid",
            n_robots=brain.n_robots,
            shape=[h, w],
            base=[base % w, base // w],
            strategy=brain.config.strategy,
            map=getattr(terrain, "name", None),
        )
        if world is not None:
            self.header["short_range"] = body.short.range / world.frame.cell_size  # cells
        else:
            self.header["short_range"] = body.short_range
        self._physics_header(world)
        self._seen = [np.full(h * w, -1, np.int32) for _ in range(brain.n_robots)]

    def _physics_header(self, world: Any) -> None:
        if world is None:
            self.header.update(units="cell", cell_size=1.0, time_unit="tick")
            return
        self.header.update(units="m", cell_size=world.frame.cell_size, time_unit="s")
        self.static["heights"] = world.heightfield.cell_centre_heights.astype(np.float16)
        self.header["rover_size"] = _rover_size(world)

    def _start_anomaly(self, ep: Any) -> None:
        body = ep.body
        field = body.field
        kind = "paper" if hasattr(field, "cap") else "physical"
        cap = getattr(field, "cap", getattr(field, "breakdown", None))
        devils = [
            {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d}
            for d in (_devil_items(d) for d in field.devils)
        ]
        world = getattr(body, "world", None)  # the physics body's rovers stand in a world
        self._physics = world is not None
        if world is not None:
            self.static["hazard"] = np.asarray(world.terrain.hazard, np.uint8)
        else:
            self.static["hazard"] = np.ones((body.height, body.width), np.uint8)
        self.header.update(
            mission="anomaly",
            body="physics" if self._physics else "grid",
            n_robots=body.n_robots,
            shape=[body.height, body.width],
            units="m",
            cell_size=body.cell_size,
            time_unit="s",
            field={"kind": kind, "cap": cap, "devils": devils},
            sensor_height=body.sensor_height,
        )
        if world is not None:
            self.header["map"] = world.terrain.name
            self._physics_header(world)  # heights and rover size for the replay
        team = getattr(ep, "team", None)
        if hasattr(team, "tracks") and hasattr(team, "first_posts"):  # the listening array
            self._team = team
            self.header["strategy"] = "array"
            self.static["posts"] = np.asarray(team.first_posts, np.float32).reshape(-1, 2)

    def _sample_tracks(self, tick: int) -> None:
        """The array's tracks as the team holds them after ``tick``: a track is known from the
        tick its event was fitted (an event still open at the run's end is fitted after the
        last tick: the record has its tracks, the trace does not)."""
        now = {id(src): src for src in self._team.tracks}
        if now.keys() == self._held.keys():
            return
        for key in self._held.keys() - now.keys():  # replaced (joined) or dropped
            self._track_ticks[self._held.pop(key)[1]][1] = tick
        for key in now.keys() - self._held.keys():
            src = now[key]  # held here too, so its id stays its own while it is open
            self._held[key] = (src, len(self._track_rows))
            self._track_rows.append(
                [src.x, src.y, src.vx, src.vy, src.t_ref, src.t_on, src.t_off, src.strength]
            )
            self._track_ticks.append([tick, -1])

    def _start_drive(self, ep: Any) -> None:
        world = ep.world
        self._physics = True
        h, w = world.terrain.shape
        self.static["hazard"] = np.asarray(world.terrain.hazard, np.uint8)
        self.header.update(
            mission="drive", body="physics", n_robots=ep.n_robots, shape=[h, w],
            map=world.terrain.name,
            path=[list(map(float, p)) for p in ep.path],
        )  # fmt: skip
        self._physics_header(world)

    # ------------------------------------------------------------------ sampling
    def _sample(self, ep: Any, tick: int) -> None:
        self._last = tick
        self._ticks.append(tick)
        mission = self.header["mission"]
        if mission == "explore":
            self._sample_explore(ep, tick)
        elif mission == "anomaly":
            self._sample_anomaly(ep)
            if self._team is not None:
                self._sample_tracks(tick)
        else:
            self._time.append(ep.world.time - ep.t0)
            self._sample_rovers(ep.rovers)

    def _sample_rovers(self, rovers: list) -> None:
        pos, quat, yaw = [], [], []
        for r in rovers:
            p = r.pose
            pos.append((p.x, p.y, p.z))
            yaw.append(p.yaw)
            # the orientation of the pose above (a kinematic rover's PyBullet body may lag it)
            quat.append(r.orientation)
        self._pos.append(pos)
        self._quat.append(quat)
        self._yaw.append(yaw)

    def _sample_explore(self, ep: Any, tick: int) -> None:
        brain, body = ep.brain, ep.body
        n = brain.n_robots
        if self._physics:
            self._time.append(body.world.time)
            self._sample_rovers(body.rovers)
        else:
            self._time.append(float(tick))
            poses = [body.pose(k) for k in range(n)]
            self._pos.append([p[:3] for p in poses])
            self._yaw.append([p[3] for p in poses])
        views = [brain.robot_view(k) for k in range(n)]
        self._mode.append([MODES.index(v.mode) for v in views])
        self._target.append([v.target for v in views])
        self._known.append([v.known_cells for v in views])
        self._unique.append(float(brain.ledger.unique_per_robot().mean()))
        for k in range(n):
            seen = self._seen[k]
            new = brain.known_mask(k) & (seen < 0)
            if new.any():
                seen[new] = tick

    def _sample_anomaly(self, ep: Any) -> None:
        body, t = ep.body, ep.time
        n = body.n_robots
        self._time.append(float(t))
        poses = [body.pose(k) for k in range(n)]
        self._pos.append([p[:3] for p in poses])
        self._yaw.append([p[3] for p in poses])  # a physics rover's heading; grid: 0
        devils = []
        for d in body.field.devils:
            devils.append(d.position(t) if d.active(t) else (math.nan, math.nan))
        self._devils.append(devils)
        preds = ep.predictions or []
        row = [(math.nan,) * 3] * n
        for k, p in enumerate(preds[:n]):
            if p.located:
                s = math.nan if p.strength is None else p.strength
                row[k] = (p.x, p.y, s)
        self._pred.append(row)

    # ------------------------------------------------------------------ output
    def arrays(self) -> dict[str, np.ndarray]:
        """Every array of the trace (as :func:`save_trace` writes them)."""
        n = self.header["n_robots"]
        t = len(self._ticks)
        out = dict(self.static)
        out["tick"] = np.asarray(self._ticks, np.int32)
        out["time"] = np.asarray(self._time, np.float32)
        out["pos"] = np.asarray(self._pos, np.float32).reshape(t, n, 3)
        out["yaw"] = np.asarray(self._yaw, np.float16).reshape(t, n)
        if self._quat:
            out["quat"] = np.asarray(self._quat, np.float16).reshape(t, n, 4)
        if self.header["mission"] == "explore":
            out["mode"] = np.asarray(self._mode, np.int8).reshape(t, n)
            out["target"] = np.asarray(self._target, np.int32).reshape(t, n)
            out["known"] = np.asarray(self._known, np.int32).reshape(t, n)
            out["unique"] = np.asarray(self._unique, np.float32)
            robots, cells, ticks = [], [], []
            for k, seen in enumerate(self._seen):
                idx = np.flatnonzero(seen >= 0)
                robots.append(np.full(idx.size, k, np.int8))
                cells.append(idx.astype(np.int32))
                ticks.append(seen[idx])
            order = np.argsort(np.concatenate(ticks), kind="stable")
            out["seen_robot"] = np.concatenate(robots)[order]
            out["seen_cell"] = np.concatenate(cells)[order]
            out["seen_tick"] = np.concatenate(ticks)[order].astype(np.int32)
        if self.header["mission"] == "anomaly":
            d = len(self.header["field"]["devils"])
            out["devil_pos"] = np.asarray(self._devils, np.float32).reshape(t, d, 2)
            out["pred"] = np.asarray(self._pred, np.float32).reshape(t, n, 3)
            if self._team is not None:
                # x, y [m] at t_ref, vx, vy [m/s], t_ref, t_on, t_off [s] (inf: unbounded),
                # strength; the ticks each version was held (until -1: to the end)
                out["track"] = np.asarray(self._track_rows, np.float64).reshape(-1, 8)
                out["track_ticks"] = np.asarray(self._track_ticks, np.int32).reshape(-1, 2)
        ev = self._events
        out["ev_tick"] = np.asarray([e.tick for e in ev], np.int32)
        out["ev_kind"] = np.asarray([EVENT_KINDS.index(e.kind.value) for e in ev], np.int8)
        out["ev_robot"] = np.asarray([e.robot for e in ev], np.int8)
        out["ev_partner"] = np.asarray(
            [NO_PARTNER if e.partner is None else e.partner for e in ev], np.int16
        )
        out["ev_cell"] = np.asarray([-1 if e.cell is None else e.cell for e in ev], np.int32)
        out["ev_value"] = np.asarray(
            [math.nan if e.value is None else e.value for e in ev], np.float32
        )
        return out

    def save(self, path: str | Path) -> Path:
        return save_trace(path, self.header, self.arrays())


def _devil_items(d: Any) -> list[tuple[str, Any]]:
    names = ("x", "y", "strength", "vx", "vy", "height", "t_start", "lifetime")
    return [(k, float(getattr(d, k))) for k in names]


def _rover_size(world: Any) -> list[float]:
    """(length, width, height) [m] of the first rover's bounding box (for replay markers)."""
    if not world.rovers:
        return [0.5, 0.4, 0.3]
    r = world.rovers[0]
    lo, hi = r.world.client.getAABB(r.body, -1)
    return [round(float(b - a), 3) for a, b in zip(lo, hi, strict=True)]


def save_trace(path: str | Path, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> Path:
    """Write a trace file (compressed npz; the header as JSON bytes)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = np.frombuffer(json.dumps(header, sort_keys=True).encode(), np.uint8)
    # Under a temporary name, renamed when complete: a run killed mid-write, or a disk that
    # fills up, leaves no half trace under the final name (and no temporary file but after a kill).
    with atomic_output(path) as tmp, open(tmp, "wb") as f:  # np.savez would append ".npz"
        np.savez_compressed(f, header=blob, **arrays)
    return path


@dataclass
class Trace:
    """A loaded trace: ``header`` (dict) and ``arrays`` (name -> numpy array)."""

    header: dict[str, Any]
    arrays: dict[str, np.ndarray]

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def __contains__(self, key: str) -> bool:
        return key in self.arrays

    @property
    def n_robots(self) -> int:
        return int(self.header["n_robots"])

    @property
    def shape(self) -> tuple[int, int]:
        h, w = self.header["shape"]
        return int(h), int(w)

    def events(self) -> list[Event]:
        """The events as :class:`~marsbullet.brain.events.Event` tuples (cells flat)."""
        kinds = [EventKind(k) for k in self.header["event_kinds"]]
        out = []
        a = self.arrays
        for i in range(a["ev_tick"].size):
            partner = int(a["ev_partner"][i])
            cell = int(a["ev_cell"][i])
            value = float(a["ev_value"][i])
            out.append(
                Event(
                    int(a["ev_tick"][i]),
                    kinds[int(a["ev_kind"][i])],
                    int(a["ev_robot"][i]),
                    None if partner == NO_PARTNER else partner,
                    None if cell < 0 else cell,
                    None if math.isnan(value) else value,
                )
            )
        return out


#: Bounds on what a trace file may make us allocate, read from the headers before any data:
#: all arrays together, and the JSON header. A full 2000x2000 physics run is far below both.
MAX_TRACE_BYTES = 160 * 1024**2
MAX_HEADER_BYTES = 1 << 20
MAX_ROBOTS = 256
MISSIONS = ("explore", "anomaly", "drive")


def _bad(path: str | Path, why: str):
    from marsbullet.core.errors import InputError

    return InputError("trace", f"{path} is not a valid marsbullet trace: {why}")


def _read_members(path: str | Path) -> dict[str, np.ndarray]:
    """Every array of the trace's zip, each checked from its .npy header first (shape, dtype,
    total size), so a header claiming 10**9 robots is refused before anything is allocated."""
    import zipfile

    from marsbullet.core.errors import InputError
    from marsbullet.terrain.maps import check_array_size, npy_header

    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise _bad(path, f"not a .npz (zip) file ({exc})") from None
    arrays: dict[str, np.ndarray] = {}
    with zf:
        total = 0
        members = [n for n in zf.namelist() if n.endswith(".npy")]
        if "header.npy" not in members:
            raise _bad(path, "no header")
        try:
            for name in members:
                with zf.open(name) as fh:
                    shape, dtype = npy_header(fh, f"{path}:{name}", "trace")
                limit = MAX_HEADER_BYTES if name == "header.npy" else MAX_TRACE_BYTES - total
                check_array_size(shape, dtype, f"{path}:{name}", "trace", limit)
                total += int(np.prod(shape, dtype=object)) * dtype.itemsize
            for name in members:
                with zf.open(name) as fh:
                    arrays[name.removesuffix(".npy")] = np.lib.format.read_array(
                        fh, allow_pickle=False
                    )
        except InputError:
            raise
        except (zipfile.BadZipFile, OSError, EOFError, ValueError, zlib_error()) as exc:
            raise _bad(path, f"damaged data ({type(exc).__name__}: {exc})") from None
    return arrays


def zlib_error() -> type[Exception]:
    import zlib

    return zlib.error


def _header(path: str | Path, blob: np.ndarray) -> dict[str, Any]:
    if blob.dtype != np.uint8 or blob.ndim != 1:
        raise _bad(path, "the header is not JSON bytes")
    try:
        header = json.loads(blob.tobytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise _bad(path, "the header is not UTF-8 text") from None
    except (ValueError, RecursionError) as exc:
        raise _bad(path, f"the header is not JSON ({exc})") from None
    if not isinstance(header, dict):
        raise _bad(path, "the header is not a JSON object")
    return header


def _want(path, header: dict[str, Any], key: str, check, what: str) -> Any:
    value = header.get(key)
    if not check(value):
        raise _bad(path, f"header {key!r} must be {what}, got {value!r}"[:300])
    return value


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) and math.isfinite(v)


def validate_trace(path: str | Path, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """The schema a renderer relies on: header fields and their types, every array's dtype kind
    and shape against (T samples, N robots, H x W cells), at least one sample, finite times,
    and indices (modes, event kinds, robots, cells) in range. ``_bad`` InputError otherwise."""
    from marsbullet.terrain.maps import MAX_SIDE

    mission = _want(path, header, "mission", lambda v: v in MISSIONS, " or ".join(MISSIONS))
    _want(path, header, "body", lambda v: v in ("grid", "physics"), "grid or physics")
    n = _want(path, header, "n_robots", lambda v: _is_int(v) and 1 <= v <= MAX_ROBOTS,
              f"an integer in 1..{MAX_ROBOTS}")  # fmt: skip
    shape = _want(
        path, header, "shape",
        lambda v: isinstance(v, list) and len(v) == 2
        and all(_is_int(x) and 1 <= x <= MAX_SIDE for x in v),
        f"[H, W], each 1..{MAX_SIDE}",
    )  # fmt: skip
    _want(path, header, "units", lambda v: v in ("cell", "m"), "cell or m")
    _want(path, header, "cell_size", lambda v: _is_num(v) and v > 0, "a positive number")
    kinds = _want(path, header, "event_kinds",
                  lambda v: isinstance(v, list) and all(k in EVENT_KINDS for k in v),
                  "a list of event kinds")  # fmt: skip
    modes = header.get("modes", list(MODES))
    if mission == "anomaly":
        _want(path, header, "field",
              lambda v: isinstance(v, dict) and isinstance(v.get("devils"), list)
              and all(isinstance(d, dict) for d in v["devils"]),
              "an object with a list of devils")  # fmt: skip
    h, w = shape

    def arr(name: str, kind: str, dims: tuple[int | None, ...], optional: bool = False):
        a = arrays.get(name)
        if a is None:
            if optional:
                return None
            raise _bad(path, f"no {name!r} array")
        if a.dtype.kind not in kind or a.ndim != len(dims):
            raise _bad(path, f"{name!r} is {a.dtype} with {a.ndim} axes")
        for got, want in zip(a.shape, dims, strict=True):
            if want is not None and got != want:
                raise _bad(path, f"{name!r} has shape {a.shape}")
        return a

    ticks = arr("tick", "iu", (None,))
    t = ticks.shape[0]
    if t == 0:
        raise _bad(path, "it holds no samples")
    time = arr("time", "f", (t,))
    if not np.isfinite(time).all():
        raise _bad(path, "'time' holds NaN or infinite values")
    for name, axis in (("tick", ticks), ("time", time)):
        back = np.flatnonzero(np.diff(axis) < 0)
        if back.size:
            raise _bad(path, f"{name!r} runs backwards at sample {int(back[0]) + 1}")
    # positions on (or near) the map: a renderer maps them to pixels
    reach = 10.0 * max(h, w) * float(header["cell_size"]) + 100.0
    for name, dims, bound in (("pos", (t, n, 3), None), ("yaw", (t, n), 1e6),
                              ("quat", (t, n, 4), 2.0)):  # fmt: skip
        a = arr(name, "f", dims, optional=name == "quat")
        if a is None:
            continue
        with np.errstate(invalid="ignore", over="ignore"):  # float16 arrays, huge values
            finite = np.isfinite(a).all()
            if name == "pos":
                inside = finite and bool((np.abs(a[..., :2]) <= reach).all())
                inside = inside and bool((np.abs(a[..., 2]) <= 1e6).all())
            else:
                inside = finite and bool((np.abs(a) <= bound).all())
        if not finite:
            raise _bad(path, f"{name!r} holds NaN or infinite values")
        if not inside:
            raise _bad(path, f"{name!r} holds values far outside the map")
    arr("hazard", "iu", (h, w))
    arr("heights", "f", (h, w), optional=header["body"] != "physics")

    def in_range(name: str, lo: int, hi: int) -> None:
        a = arrays.get(name)
        if a is not None and a.size and (a.min() < lo or a.max() >= hi):
            raise _bad(path, f"{name!r} holds values outside {lo}..{hi - 1}")

    ev = arr("ev_tick", "iu", (None,)).shape[0]
    for name in ("ev_kind", "ev_robot", "ev_partner", "ev_cell"):
        arr(name, "iu", (ev,))
    arr("ev_value", "f", (ev,))
    in_range("ev_kind", 0, len(kinds))
    in_range("ev_robot", 0, n)
    in_range("ev_partner", NO_PARTNER, n)
    in_range("ev_cell", -1, h * w)
    if mission == "explore":
        for name, kind in (("mode", "iu"), ("target", "iu"), ("known", "iu")):
            arr(name, kind, (t, n))
        arr("unique", "f", (t,))
        in_range("mode", 0, len(modes) if isinstance(modes, list) else len(MODES))
        in_range("target", -1, h * w)
        s = arr("seen_robot", "iu", (None,)).shape[0]
        arr("seen_cell", "iu", (s,))
        arr("seen_tick", "iu", (s,))
        in_range("seen_robot", 0, n)
        in_range("seen_cell", 0, h * w)
    if mission == "anomaly":
        arr("devil_pos", "f", (t, len(header["field"]["devils"]), 2))
        arr("pred", "f", (t, n, 3))
        track = arr("track", "f", (None, 8), optional=True)
        if track is not None:
            arr("track_ticks", "iu", (track.shape[0], 2))
            arr("posts", "f", (None, 2))
            with np.errstate(invalid="ignore"):
                if not np.isfinite(track[:, [0, 1, 2, 3, 4, 7]]).all() or np.isnan(track).any():
                    raise _bad(path, "'track' holds NaN or infinite values")
                if not (np.abs(track[:, :2]) <= reach).all():
                    raise _bad(path, "'track' holds values far outside the map")


def load_trace(path: str | Path) -> Trace:
    """Read a trace written by :class:`TraceWriter`, bounded and validated (sizes from the
    headers before any data, then :func:`validate_trace`); InputError naming the trace for any
    other file: a FIFO or device, a damaged zip, a header that is not UTF-8 JSON, ..."""
    from marsbullet.core.errors import InputError
    from marsbullet.core.paths import regular_input

    regular_input(path, "trace", "trace file")
    arrays = _read_members(path)
    header = _header(path, arrays.pop("header"))
    if header.get("format") != FORMAT:
        raise InputError("trace", f"{path} is not a marsbullet trace")
    version = header.get("version", 0)
    if not _is_int(version) or version > VERSION:
        raise InputError("trace", f"{path} has trace version {version!r} > {VERSION}")
    validate_trace(path, header, arrays)
    return Trace(header, arrays)


__all__ = ["BASE", "Trace", "TraceWriter", "load_trace", "save_trace"]
