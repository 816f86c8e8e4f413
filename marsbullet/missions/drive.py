"""Run command "drive": spawn rovers on a map in the physics body and drive waypoint paths.

A physics smoke run and a building block for sweeps of physics jobs: every rover starts at its
cell, settles, then follows the same waypoint list (cells, converted to world metres at cell
centres) until it arrives, gets stuck or tips over, or the time runs out. The record holds the
final pose, status, time and distance per rover; wall-clock figures sit under ``timing`` only.

Every input is checked before PyBullet is touched (PyBullet's own load errors only say
"Cannot load URDF file").
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

from pydantic import Field as PField

from marsbullet.bodies.physics.config import SOLVER_ITERATIONS
from marsbullet.bodies.physics.control import DRIVING, FELL, STUCK, TIPPED
from marsbullet.brain.events import Event, EventKind
from marsbullet.core.config import StrictModel
from marsbullet.core.errors import InputError
from marsbullet.episode import Hook, Termination, run_episode
from marsbullet.episode.hooks import EventLog
from marsbullet.fields.placement import DevilPlacement

#: Bounds that keep a drive's time and memory in reason: rovers, waypoints, simulated seconds.
MAX_ROVERS = 50
MAX_WAYPOINTS = 10_000
MAX_SECONDS = 86_400.0  # one simulated day
#: Most physics steps of one drive (settle + timeout): a simulated day at the default 60 Hz.
MAX_PHYSICS_STEPS = 6_000_000

#: What a placed devil leaves open: paper-field strength [V m] (E = S / r^2) and charge height.
DEVIL_STRENGTH = 25_000.0
DEVIL_HEIGHT = 75.0


class Params(StrictModel):
    """Inputs of one drive run (seed excluded). Positions in cells, lengths in m, times in s."""

    map: str = PField("flat", description="rugged | flat | path to a .npz/.npy/.png hazard map")
    urdf: str | None = PField(None, description="rover URDF; none: the shipped rover.urdf")
    starts: list[tuple[int, int]] = PField(
        default_factory=lambda: [(50, 50)],
        min_length=1,
        max_length=MAX_ROVERS,
        description=f"start cell of each rover, X,Y;X,Y (at most {MAX_ROVERS})",
    )
    waypoints: list[tuple[float, float]] = PField(
        default_factory=list,
        max_length=MAX_WAYPOINTS,
        description="cells every rover drives through, X,Y;X,Y",
    )
    cell_size: float = PField(1.0, gt=0, le=100, description="metres per cell")
    physics_dt: float = PField(
        1.0 / 60.0, ge=1e-3, le=0.1, description="physics time step [s], 0.001-0.1"
    )
    control_period: float = PField(
        6.0 / 60.0, ge=1e-3, le=10.0, description="control period [s], a multiple of --physics-dt"
    )
    solver_iterations: int = PField(
        SOLVER_ITERATIONS, ge=1, le=1000, description="PyBullet solver iterations"
    )
    max_speed: float = PField(0.2, gt=0, description="rover speed limit [m/s]")
    timeout: float = PField(
        600.0, gt=0, le=MAX_SECONDS, description="simulated seconds after settling"
    )
    settle: float = PField(
        1.0, ge=0, le=MAX_SECONDS, description="simulated seconds to settle before driving"
    )
    devil: DevilPlacement | None = PField(
        None,
        description="a dust devil for the field mills (paper field, world metres), e.g. "
        "x=16,y=10.5 (keys as anomaly --devil-list; strength default 25000 V*m)",
    )
    gui: bool = PField(False, description="open the PyBullet GUI")


def check(params: Params, maps=None) -> None:
    """The run's input checks without running (a sweep calls it for every parameter set)."""
    _prepare(params, maps)


def check_display(gui: bool, field: str = "gui") -> None:
    """The PyBullet GUI needs an X display: without one PyBullet exits the process."""
    import os
    import sys

    if gui and sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        raise InputError(field, "no display: $DISPLAY is not set (drop --gui to run headless)")


def _prepare(params: Params, maps=None):
    """Everything that can fail on user input, before a PyBullet client exists."""
    from marsbullet.bodies.physics.checks import check_spawn, default_urdf
    from marsbullet.bodies.physics.config import PhysicsConfig
    from marsbullet.bodies.physics.urdf import read_rover_urdf
    from marsbullet.terrain.heightfield import GridFrame, HeightfieldConfig, check_size
    from marsbullet.terrain.maps import load_cached

    check_display(params.gui)
    terrain = load_cached(params.map, maps, "map")
    model = read_rover_urdf(params.urdf or default_urdf())
    config = PhysicsConfig(
        physics_dt=params.physics_dt,
        control_period=params.control_period,
        solver_iterations=params.solver_iterations,
        gui=params.gui,
    )
    config.check_speed(params.max_speed, model.wheel_radius)
    steps = (params.timeout + params.settle) / params.physics_dt
    if steps > MAX_PHYSICS_STEPS:  # each step costs real time: refuse a run that would not end
        raise InputError(
            "physics_dt",
            f"--timeout plus --settle at this step is {steps:.3g} physics steps "
            f"(at most {MAX_PHYSICS_STEPS:.3g})",
        )
    hf = HeightfieldConfig(cell_size=params.cell_size)
    check_size(terrain.shape, hf)
    for cell in params.starts:
        check_spawn(terrain, cell, "starts")
    if len(set(params.starts)) != len(params.starts):
        raise InputError("starts", "two rovers cannot start in the same cell")
    h, w = terrain.shape
    for x, y in params.waypoints:
        if not (0 <= x < w and 0 <= y < h):
            raise InputError("waypoints", f"({x:g}, {y:g}) is outside the {w}x{h} map")
    GridFrame(w, h, params.cell_size)
    return terrain, model, config, hf


class DriveEpisode:
    """Rovers follow one waypoint path; a tick is one control period of the world.

    The episode completes when every rover has stopped driving (arrived, stuck or tipped)."""

    mission = "drive"

    def __init__(self, world, rovers, path) -> None:
        self.world, self.rovers, self.path = world, rovers, path
        self.n_robots = len(rovers)
        self.t0 = world.time
        self.finished: dict[int, float] = {}  # rover -> time [s] it stopped driving
        self._events: list[Event] = []

    def start(self) -> None:
        for rover in self.rovers:
            rover.follow(self.path)
        self._check(0)

    def tick(self, tick: int) -> None:
        self.world.step()
        self._check(tick)

    def _check(self, tick: int) -> None:
        for i, rover in enumerate(self.rovers):
            if i not in self.finished and rover.status != DRIVING:
                self.finished[i] = self.world.time - self.t0
                kind = {TIPPED: EventKind.LOST, FELL: EventKind.LOST, STUCK: EventKind.BLOCKED}.get(
                    rover.status
                )
                if kind is not None:
                    self._events.append(Event(tick, kind, i))

    def drain_events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    def termination(self) -> Termination | None:
        return Termination.COMPLETED if len(self.finished) == self.n_robots else None

    def pose(self, k: int) -> tuple[float, float, float, float]:
        p = self.rovers[k].pose
        return (p.x, p.y, p.z, p.yaw)


def input_files(params: Params) -> dict[str, str]:
    """Parameters naming input files (their content is part of a sweep's run key)."""
    from marsbullet.terrain.maps import map_file

    files = {"map": map_file(params.map), "urdf": params.urdf}
    return {name: path for name, path in files.items() if path is not None}


def run(params: Params, seed: int, hooks: Sequence[Hook] = ()) -> dict[str, Any]:
    from marsbullet.core.seeding import check_seed

    seed = check_seed(seed)  # the Python API too: a bool is no seed, numpy ints become int
    from marsbullet.episode.loop import check_run_inputs

    params, hooks = check_run_inputs(params, Params, hooks)  # named errors, not deep ones
    terrain, model, config, hf = _prepare(params)
    from marsbullet.bodies.physics.control import DriveLimits
    from marsbullet.bodies.physics.world import PhysicsWorld

    field = None
    if params.devil is not None:
        from marsbullet.fields import make_field

        field = make_field("paper", [params.devil.to_devil(DEVIL_STRENGTH, DEVIL_HEIGHT)])
    wall0, cpu0 = time.perf_counter(), time.process_time()
    limits = DriveLimits(max_speed=params.max_speed)
    with PhysicsWorld(terrain, config, seed=seed, heightfield=hf, field=field) as world:
        rovers = [world.add_rover(c, urdf=model.path, limits=limits) for c in params.starts]
        world.settle(params.settle)
        t0 = world.time
        # waypoints are cells (may be fractional): centre of cell (x, y) is ((x+.5)s, (y+.5)s)
        path = [tuple(map(float, p)) for p in world.frame.cell_to_world(params.waypoints)]
        episode = DriveEpisode(world, rovers, path)
        events = EventLog()
        outcome = run_episode(
            episode,
            [events, *hooks],
            max_ticks=math.ceil(params.timeout / config.control_period - 1e-9),
        )
        finished = episode.finished
        sim_time = world.time - t0
        records = []
        for i, r in enumerate(rovers):
            rec = r.record()
            rec["time"] = round(finished.get(i, sim_time), 6)
            rec["arrived"] = r.status == "arrived"
            rec["stuck"] = r.status == "stuck"
            rec["tipped"] = r.status == "tipped"
            rec["fell_through_terrain"] = r.status == "fell_through_terrain"
            rec["timed_out"] = r.status == DRIVING
            if r.mill is not None and r.mill.readings:
                last = r.mill.readings[-1]
                rec["mill_last"] = round(last.value, 6)
                rec["mill_max"] = round(max(x.value for x in r.mill.readings), 6)
            records.append(rec)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    total = sim_time + params.settle
    return {
        "command": "drive",
        "seed": seed,
        "params": params.model_dump(mode="json"),
        "map": terrain.name,
        "map_shape": list(terrain.shape),
        "cell_size": params.cell_size,
        "urdf": model.path.name,
        "physics_dt": config.physics_dt,
        "control_period": config.control_period,
        "waypoints": [list(p) for p in params.waypoints],
        "termination": outcome.termination.value,
        "steps": outcome.ticks,
        "sim_time": round(sim_time, 6),
        "rovers": records,
        "events": events.to_json(),
        "timing": {
            "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3),
            "realtime_factor": round(total / cpu, 1) if cpu > 0 else None,
        },
    }


def summary(record: dict[str, Any]) -> str:
    """A line per rover and one for the run (what ``marsbullet drive`` prints without --json)."""
    lines = [
        f"{r['name']}: {r['status']}{' (' + r['fault'] + ')' if r['fault'] else ''} at "
        f"({r['pose']['x']:.2f}, {r['pose']['y']:.2f}) m, cell {tuple(r['cell'])}, "
        f"{r['distance']:.2f} m in {r['time']:.1f} s"
        for r in record["rovers"]
    ]
    rtf = record["timing"]["realtime_factor"]
    lines.append(f"{record['map']}: {record['sim_time']:.1f} s simulated at {rtf}x real time")
    return "\n".join(lines)
