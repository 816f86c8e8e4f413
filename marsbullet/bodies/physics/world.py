"""The physics body's world: one PyBullet client, one heightfield, rovers, stations, radios.

    with PhysicsWorld(terrain, PhysicsConfig(), seed=3, field=devil) as world:
        rover = world.add_rover((50, 50))
        rover.follow(world.cells_to_world([(52, 50), (55, 53)]))
        while rover.status == "driving":
            world.step()              # one control period

A world owns its own client (DIRECT unless ``gui=True``; never the global client), is built
fresh per run and released by :meth:`close` (or the context manager), so nothing - shapes,
URDF caches, memory - leaks into the next run in the same process.
"""

from __future__ import annotations

import contextlib
import functools
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from marsbullet.core.stdio import pybullet_import

with pybullet_import():  # its build banner: stderr, or nowhere in a sweep worker
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

from marsbullet.bodies.physics.checks import check_spawn, default_urdf
from marsbullet.bodies.physics.config import PhysicsConfig
from marsbullet.bodies.physics.control import DRIVING, DriveLimits, FollowerGains
from marsbullet.bodies.physics.cost import CostAccount
from marsbullet.bodies.physics.frames import rotate, yaw_quat
from marsbullet.bodies.physics.kinematic import NEAR_GAP, BenignGround, footprint_radius
from marsbullet.bodies.physics.radio import (
    BODY_GROUP,
    TERRAIN_GROUP,
    RadioSpec,
    Transfer,
    rays_clear,
)
from marsbullet.bodies.physics.rover import Rover, Station, antenna_array
from marsbullet.bodies.physics.sensors import (
    MillBank,
    MillSensor,
    MillSpec,
    Odometry,
    OdometryNoise,
)
from marsbullet.bodies.physics.urdf import read_rover_urdf
from marsbullet.core.assets import asset_path
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams
from marsbullet.core.stdio import c_stdout_to_stderr as _stdout_to_stderr
from marsbullet.terrain.heightfield import Heightfield, HeightfieldConfig, build_heightfield
from marsbullet.terrain.maps import TerrainMap
from marsbullet.terrain.traversability import RoverLimits, TraversabilityMap

DEFAULT_MILL = MillSpec()
SPAWN_CLEARANCE = 0.03  # [m] wheels start this far above the ground hit by the spawn ray
SIGHT_TARGET_HEIGHT = 0.1  # [m] a cell counts as seen if this point above its centre is visible
# Swept-footprint test (PhysicsConfig.near_rule "swept"): two bodies may come into contact
# within a control period only if their centres are closer than their footprint radii, plus
# the distance both can drive in the period at top speed, plus this margin (pushes, wobble)
REACH_MARGIN = 0.1  # [m]
STATION_RADIUS = 0.71  # [m] the base station's 1 m x 1 m box, about its centre
# [m] of ground beyond the map's edge, the edge's heights carried on (collision shape only): a
# rover pushed over the edge stands on ground and drives back, instead of falling off the end
# of the heightfield. The map, its cells and every height lookup are unchanged.
APRON = 2.0


class PhysicsWorld:
    """A fresh PyBullet world over ``terrain``. See the module docstring."""

    def __init__(
        self,
        terrain: TerrainMap,
        config: PhysicsConfig | None = None,
        seed: int = 0,
        heightfield: HeightfieldConfig | Heightfield | None = None,
        field=None,
    ) -> None:
        self.config = cfg = config or PhysicsConfig()
        self.terrain = terrain
        self.streams = Streams(seed)
        self.field = field
        hf = heightfield
        self.heightfield = hf if isinstance(hf, Heightfield) else build_heightfield(terrain, hf)
        self.frame = self.heightfield.frame
        self.time = 0.0  # [s] simulation time
        self.steps = 0  # control steps taken
        self.physics_cpu = 0.0  # [s] CPU spent inside stepSimulation (for overhead figures)
        self.cost = CostAccount()  # what the periods were simulated as, and their time
        self._no_contact: set[tuple[int, int]] = set()  # body pairs that never collide
        self.rovers: list[Rover] = []
        self._milled: list[Rover] = []  # rovers with a field mill
        self.stations: list[Station] = []
        self.transfers: list[Transfer] = []
        self._radio_rng = self.streams.rng("radio")
        self._mills = MillBank(field, self.streams.rng("mill"))
        self._mill_next: float | None = None  # [s] earliest time a field mill is due
        self.pb = pybullet
        with _stdout_to_stderr():
            self.client = BulletClient(pybullet.GUI if cfg.gui else pybullet.DIRECT)
        c = self.client
        if not cfg.renderer and not cfg.gui:
            with _stdout_to_stderr():
                c.unloadPlugin(c.loadPlugin("tinyRendererPlugin"))
        c.resetSimulation()
        c.setGravity(0.0, 0.0, -cfg.gravity)
        c.setPhysicsEngineParameter(
            fixedTimeStep=cfg.physics_dt,
            numSolverIterations=cfg.solver_iterations,
            numSubSteps=cfg.substeps if cfg.substeps > 1 else 0,
            deterministicOverlappingPairs=1,
            enableFileCaching=0,  # a rewritten URDF at the same path must not load stale
        )
        if cfg.contact_erp is not None:
            c.setPhysicsEngineParameter(contactERP=cfg.contact_erp)
        self._n_steps = cfg.steps_per_control
        self._step_physics = c.stepSimulation  # bound once: BulletClient wraps per attribute
        self._ray_batch = c.rayTestBatch
        self.terrain_body = self._make_terrain()
        self._benign: dict[
            float, tuple[BenignGround, BenignGround]
        ] = {}  # per footprint radius (fidelity adaptive)
        self._benign_by_rover: dict[int, tuple[BenignGround, BenignGround]] = {}

    # ------------------------------------------------------------------ terrain
    def _make_terrain(self) -> int:
        c, hf = self.client, self.heightfield
        # Padding every side alike keeps PyBullet's centring (the middle of the grid, and of the
        # height range: edge copies add no new extreme), so the map's vertices stay in place
        # at hf.body_position(); height_xy clamps at the edge, so it agrees on the apron too.
        pad = math.ceil(APRON / hf.spacing - 1e-9)
        heights = np.pad(hf.heights, pad, mode="edge")
        shape = c.createCollisionShape(
            pybullet.GEOM_HEIGHTFIELD,
            meshScale=[hf.spacing, hf.spacing, 1.0],
            heightfieldData=heights.ravel(order="C"),
            numHeightfieldRows=heights.shape[1],
            numHeightfieldColumns=heights.shape[0],
        )
        visual = -1  # PyBullet's default: the heightfield's own triangle mesh, for the renderer
        if not self.config.renderer and not self.config.gui:
            # Without a renderer nothing draws the terrain, but createMultiBody still copies
            # the heightfield's render mesh (~50 MB at 160k vertices) into the body's link,
            # because a link without a visual shape falls back to its collision geometry.
            # A tiny visual shape stops the copy; it never collides (docs/physics.md, memory).
            visual = c.createVisualShape(pybullet.GEOM_SPHERE, radius=1e-3)
        body = c.createMultiBody(
            0, shape, baseVisualShapeIndex=visual, basePosition=hf.body_position()
        )
        c.changeDynamics(body, -1, lateralFriction=self.config.terrain_friction)
        c.setCollisionFilterGroupMask(body, -1, TERRAIN_GROUP, -1)
        return body

    def ground_height(self, xy) -> np.ndarray:
        """Terrain height [m] under world points (..., 2) from the height samples."""
        return self.heightfield.height_at(xy)

    def raycast_ground(self, xy: Sequence[float]) -> float:
        """Terrain height [m] under (x, y) as PyBullet sees it (straight-down ray)."""
        top = float(self.heightfield.heights.max()) + 10.0
        bottom = float(self.heightfield.heights.min()) - 10.0
        hit = self.client.rayTestBatch(
            [[xy[0], xy[1], top]], [[xy[0], xy[1], bottom]], collisionFilterMask=TERRAIN_GROUP
        )[0]
        if hit[0] < 0:
            raise InputError("start", f"no ground under ({xy[0]:.2f}, {xy[1]:.2f}) m")
        return float(hit[3][2])

    def frame_contains(self, xy: Sequence[float]) -> bool:
        w, h = self.frame.extent
        return 0.0 <= xy[0] < w and 0.0 <= xy[1] < h

    @functools.cached_property
    def traversability(self) -> TraversabilityMap:
        """Slope, step, roughness and keep-out of this world's heightfield for its rovers'
        footprint (the first rover's URDF, else the default one): the planner's cost map and
        the supervisor's manoeuvre checks (docs/physics.md, "Traversability map")."""
        model = self.rovers[0].model if self.rovers else read_rover_urdf(default_urdf())
        hf = self.heightfield
        limits = RoverLimits.from_model(model, hf.spacing)
        return TraversabilityMap.from_heights(
            hf.heights, hf.frame, hf.spacing, limits, self.terrain.hazard
        )

    def keep_out_at(self, x: float, y: float) -> bool:
        """World (x, y) lies on ground no rover may drive (off the map or over its rim, or
        keep-out in the traversability map); the supervisor checks its manoeuvres against it."""
        return self.traversability.keep_out_at(x, y)

    def cells_to_world(self, cells) -> list[tuple[float, float]]:
        """Cell (x, y) pairs -> world centres, as a waypoint list for :meth:`Rover.follow`."""
        return [tuple(map(float, p)) for p in self.frame.cell_to_world(np.asarray(cells))]

    def check_cell(self, cell: Sequence[int], field: str = "start") -> tuple[int, int]:
        return check_spawn(self.terrain, cell, field)

    # ------------------------------------------------------------------ bodies
    def add_rover(
        self,
        cell: Sequence[int],
        urdf: str | Path | None = None,
        yaw: float = 0.0,
        limits: DriveLimits | None = None,
        gains: FollowerGains | None = None,
        mill: MillSpec | None = None,
        odometry_noise: OdometryNoise | None = None,
        antenna_extension: float = 0.0,
        name: str | None = None,
    ) -> Rover:
        """Spawn a rover at the centre of ``cell`` (x, y), dropped onto the ground by raycast."""
        model = read_rover_urdf(urdf or default_urdf())
        limits = limits or DriveLimits()
        self.config.check_speed(limits.max_speed, model.wheel_radius)
        x, y = self.check_cell(cell)
        wx, wy = (float(v) for v in self.frame.cell_to_world((x, y)))
        # Lowest wheel bottom sits 1 wheel radius below the axle (base frame): clear it.
        z = self.raycast_ground((wx, wy)) + model.wheel_radius + SPAWN_CLEARANCE
        with _stdout_to_stderr():
            flags = pybullet.URDF_USE_IMPLICIT_CYLINDER if self.config.implicit_cylinders else 0
            if self.config.sleep_parked:
                flags |= pybullet.URDF_ENABLE_SLEEPING
            body = self.client.loadURDF(str(model.path), [wx, wy, z], yaw_quat(yaw), flags=flags)
        if body < 0:
            raise InputError("urdf", f"PyBullet could not load {model.path}")
        c = self.client
        for link in range(-1, c.getNumJoints(body)):
            c.setCollisionFilterGroupMask(body, link, BODY_GROUP, -1)
        # The base frame is the COM in PyBullet: re-place so the URDF base frame is at z.
        com = c.getDynamicsInfo(body, -1)[3]
        off = rotate(yaw_quat(yaw), com)
        c.resetBasePositionAndOrientation(
            body, [wx + off[0], wy + off[1], z + off[2]], yaw_quat(yaw)
        )
        i = len(self.rovers)
        mill_obj = None
        if self.field is not None:
            # the grid anomaly body's streams: same seed, same offset and noise per robot
            mill_obj = MillSensor(
                mill or DEFAULT_MILL, self.streams.rng("mill", i), self.streams.rng("sensor", i)
            )
        rover = Rover(
            self,
            i,
            body,
            model,
            limits,
            gains or FollowerGains(),
            mill_obj,
            Odometry(odometry_noise, self.streams.rng("odometry", i)),
            antenna_extension,
            name or f"rover{i}",
        )
        self.rovers.append(rover)
        if mill_obj is not None:
            self._milled.append(rover)
            self._mill_next = self.time  # sample the new mill at the next opportunity
        return rover

    def add_station(self, cell: Sequence[int], name: str = "base") -> Station:
        """A fixed base station on the ground at the centre of ``cell``."""
        x, y = self.check_cell(cell, field="base")
        wx, wy = (float(v) for v in self.frame.cell_to_world((x, y)))
        z = self.raycast_ground((wx, wy))
        path = asset_path("urdf", "base_station.urdf")
        with _stdout_to_stderr():
            body = self.client.loadURDF(str(path), [wx, wy, z], useFixedBase=True)
        c = self.client
        antenna = None
        for j in range(c.getNumJoints(body)):
            c.setCollisionFilterGroupMask(body, j, BODY_GROUP, -1)
            if c.getJointInfo(body, j)[12].decode() == "antenna":
                antenna = tuple(c.getLinkState(body, j)[4])
        c.setCollisionFilterGroupMask(body, -1, BODY_GROUP, -1)
        if antenna is None:
            raise InputError("base", f"{path.name} has no antenna link")
        station = Station(body, antenna, name)
        station.xy, station.radius = (wx, wy), STATION_RADIUS
        self.stations.append(station)
        return station

    def disable_contacts(self, a: int, b: int) -> None:
        """Bodies ``a`` and ``b`` never collide (every link pair); the swept-footprint test
        then ignores the pair too."""
        c = self.client
        for la in range(-1, c.getNumJoints(a)):
            for lb in range(-1, c.getNumJoints(b)):
                c.setCollisionFilterPair(a, b, la, lb, 0)
        self._no_contact.add((min(a, b), max(a, b)))

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        """Advance one control period: controllers -> physics steps -> sensors and radios."""
        dt = self.config.control_period
        acct, clock = self.cost, time.perf_counter
        t0 = clock()
        if self.config.fidelity == "adaptive":
            if self.config.near_rule == "gap":
                ok, threats = self._kinematic_allowed(), None
            else:
                ok, threats = self._swept_plan()
            if threats is None and self.config.freeze_parked:
                threats = self._threats()
            if threats is None:
                for rover, allowed in zip(self.rovers, ok, strict=True):
                    rover.before_step(dt, allowed)
            else:
                for rover, allowed, threat in zip(self.rovers, ok, threats, strict=True):
                    rover.before_step(dt, allowed, threat)
        else:
            for rover in self.rovers:
                rover.before_step(dt)
        t1 = clock()
        physics = self._physics_steps()
        t2 = clock()
        self.steps += 1
        self.time = self.steps * dt  # no float drift over long runs
        counts = acct.rover_periods
        for rover in self.rovers:
            rover.after_step(self.time)
            counts[rover.mode] += 1
        t3 = clock()
        self._sample_mills(self.time)
        self._mills.flush()
        t4 = clock()
        self._advance_transfers(dt)
        t5 = clock()
        acct.periods += 1
        seconds = acct.seconds
        seconds["rovers"] += (t1 - t0) + (t3 - t2)
        seconds["physics"] += physics
        seconds["mills"] += (t2 - t1 - physics) + (t4 - t3)
        seconds["transfers"] += t5 - t4

    def _touchable(self, a: int, b: int) -> bool:
        return (min(a, b), max(a, b)) not in self._no_contact

    def _swept_plan(self) -> tuple[list[int], list[bool] | None]:
        """Per rover: the ground code of :meth:`_kinematic_allowed` with "near" by the
        swept-footprint test (another body's footprint could touch this one's before the next
        control period); and, with freeze_parked, whether a driving rover could reach it."""
        period = self.config.control_period
        rovers = self.rovers
        driving = [r.status == DRIVING for r in rovers]
        speed = [r.limits.max_speed * period if r.status == DRIVING else 0.0 for r in rovers]
        reach = [r.reach + REACH_MARGIN for r in rovers]
        poses = [r.pose for r in rovers]
        ok: list[int] = []
        threats: list[bool] | None = [False] * len(rovers) if self.config.freeze_parked else None
        for i, rover in enumerate(rovers):
            if not driving[i]:
                ok.append(0)
                continue
            p, near = poses[i], False
            for j, other in enumerate(rovers):
                if j == i or not self._touchable(rover.body, other.body):
                    continue
                q = poses[j]
                gap = reach[i] + reach[j] - REACH_MARGIN + speed[i] + speed[j]
                if (q.x - p.x) ** 2 + (q.y - p.y) ** 2 < gap * gap:
                    near = True
                    if threats is not None and not driving[j]:
                        threats[j] = True
            for st in self.stations:
                if not self._touchable(rover.body, st.body):
                    continue
                gap = reach[i] + st.radius + speed[i]
                if (st.xy[0] - p.x) ** 2 + (st.xy[1] - p.y) ** 2 < gap * gap:
                    near = True
            if near:
                rover.cause = "near"
                ok.append(0)
                continue
            smooth, benign = self._benign_for(rover)
            code = 1 if smooth.clear(p.x, p.y) else 2 if benign.clear(p.x, p.y) else 0
            rover.cause = "rough"
            ok.append(code)
        return ok, threats

    def _threats(self) -> list[bool]:
        """Per rover: a driving rover could reach it within the coming control period (the
        swept-footprint test; with near_rule "gap", freeze_parked asks this alone)."""
        period = self.config.control_period
        rovers = self.rovers
        out = [False] * len(rovers)
        for j, mover in enumerate(rovers):
            if mover.status != DRIVING:
                continue
            p, v = mover.pose, mover.limits.max_speed * period
            for i, rover in enumerate(rovers):
                if i == j or rover.status == DRIVING or out[i]:
                    continue
                if not self._touchable(rover.body, mover.body):
                    continue
                q = rover.pose
                gap = rover.reach + mover.reach + REACH_MARGIN + v
                if (q.x - p.x) ** 2 + (q.y - p.y) ** 2 < gap * gap:
                    out[i] = True
        return out

    def _kinematic_allowed(self) -> list[int]:
        """Per rover: 0 where it must be simulated in full (another rover or a station within
        NEAR_GAP, or rough ground under its footprint), 1 on smooth level-1 ground, 2 on
        rougher ground up to ``kinematic_level`` (kinematic.py)."""
        poses = [r.pose for r in self.rovers]
        others = [(p.x, p.y) for p in poses] + [s.antenna_position()[:2] for s in self.stations]
        gap2 = NEAR_GAP * NEAR_GAP
        out = []
        for i, (rover, p) in enumerate(zip(self.rovers, poses, strict=True)):
            near = False
            for j, (ox, oy) in enumerate(others):
                if j != i and (ox - p.x) ** 2 + (oy - p.y) ** 2 < gap2:
                    near = True
                    break
            if near:
                rover.cause = "near"
                out.append(0)
                continue
            rover.cause = "rough"
            smooth, benign = self._benign_for(rover)
            out.append(1 if smooth.clear(p.x, p.y) else 2 if benign.clear(p.x, p.y) else 0)
        return out

    def _benign_for(self, rover: Rover) -> tuple[BenignGround, BenignGround]:
        """(level-1 ground, ground up to kinematic_level) for this rover's footprint: built once
        per footprint radius, looked up by rover index every control period."""
        grounds = self._benign_by_rover.get(rover.index)
        if grounds is None:
            m = rover.model
            radius = footprint_radius(m.supports, m.wheel_radius) + self.heightfield.spacing
            grounds = self._benign.get(radius)
            if grounds is None:
                hazard, s = self.terrain.hazard, self.frame.cell_size
                grounds = (
                    BenignGround(hazard, s, 1, radius),
                    BenignGround(hazard, s, self.config.kinematic_level, radius),
                )
                self._benign[radius] = grounds
            self._benign_by_rover[rover.index] = grounds
        return grounds

    def _idle(self) -> bool:
        """No body in the contact world could move (every rover frozen, or kinematic)."""
        for r in self.rovers:
            if not (r.frozen or r.kinematic):
                return False
        return True

    def _physics_steps(self) -> float:
        """The control period's physics steps, pausing where a field-mill sample falls due
        (a 20 Hz mill samples twice per 10 Hz control period). None at all when nothing could
        move (PhysicsConfig.skip_idle_physics). Returns the seconds spent stepping."""
        cfg = self.config
        step = not (cfg.adaptive and cfg.skip_idle_physics and self._idle())
        spent = 0.0
        n, pdt = self._n_steps, self.config.physics_dt
        t_start = self.steps * self.config.control_period
        if self._mill_next is not None and self._mill_next <= t_start + 1e-9:
            self._sample_mills(t_start, fresh=True)  # a mill added since the last step
        done = 0
        while done < n:
            chunk = n - done
            if self._mill_next is not None:
                to_due = math.ceil((self._mill_next - t_start) / pdt - 1e-6) - done
                if 0 < to_due < chunk:
                    chunk = to_due
            if step:
                t0 = time.process_time()
                w0 = time.perf_counter()
                for _ in range(chunk):
                    self._step_physics()
                spent += time.perf_counter() - w0
                self.physics_cpu += time.process_time() - t0
            done += chunk
            if done < n:
                self._sample_mills(t_start + done * pdt, fresh=True, at=done / n)
        if step:
            self.cost.physics_periods += 1
            self.cost.physics_steps += n
        return spent

    def _sample_mills(self, t: float, fresh: bool = False, at: float = 0.0) -> None:
        """Queue a sample of every mill due at ``t`` (the bank evaluates them at the end of
        the step, :meth:`MillBank.flush`)."""
        if self._mill_next is None or t + 1e-9 < self._mill_next:
            return
        height = self.heightfield.height_xy
        mills, points = [], []
        for r in self._milled:
            m = r.mill
            if t + 1e-9 >= m.next_due:
                x, y, z = r.mill_position(fresh=fresh, at=at)
                mills.append(m)
                points.append((x, y, z - height(x, y)))  # the Field protocol: z above ground
        if mills:
            self._mills.queue(t, mills, points)
        self._mill_next = min(r.mill.next_due for r in self._milled)

    def run(self, seconds: float, until=None) -> None:
        """Step for ``seconds`` of sim time, or until ``until(world)`` is true."""
        n = math.ceil(seconds / self.config.control_period - 1e-9)
        for _ in range(n):
            self.step()
            if until is not None and until(self):
                return

    def settle(self, seconds: float = 1.0) -> None:
        """Let freshly spawned bodies come to rest (wheels held) before a run starts."""
        self.run(seconds)

    # ------------------------------------------------------------------ sensing
    def cells_in_view(
        self, rover: Rover, radius_cells: float, line_of_sight: bool = False
    ) -> np.ndarray:
        """(N, 2) int cells (x, y) whose centres lie within the radius of the rover's real
        position; with ``line_of_sight`` only those whose centre (0.1 m above ground) is
        visible from the field-mill mast top over the terrain."""
        f = self.frame
        s = f.cell_size
        px, py = rover.pose.x, rover.pose.y
        r = radius_cells * s
        cand = np.add(self._window(radius_cells), (int(px // s), int(py // s)))
        cx, cy = cand[:, 0], cand[:, 1]
        centre_x, centre_y = (cx + 0.5) * s, (cy + 0.5) * s
        keep = (cx >= 0) & (cx < f.width) & (cy >= 0) & (cy < f.height)
        keep &= (centre_x - px) ** 2 + (centre_y - py) ** 2 <= (r + 1e-9) ** 2
        cells = cand[keep]
        if not line_of_sight or len(cells) == 0:
            return cells
        z = self.heightfield.cell_centre_heights[cells[:, 1], cells[:, 0]] + SIGHT_TARGET_HEIGHT
        targets = np.column_stack([centre_x[keep], centre_y[keep], z])
        eye = np.broadcast_to(np.array(rover.mill_position()), targets.shape)
        return cells[rays_clear(self.client, eye, targets)]

    @functools.lru_cache(maxsize=16)  # noqa: B019 - a handful of radii per world
    def _window(self, radius_cells: float) -> np.ndarray:
        """Integer cell offsets of every cell that can lie within the radius."""
        n = math.ceil(radius_cells) + 1
        dx, dy = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1))
        return np.stack([dx.ravel(), dy.ravel()], axis=1)

    # ------------------------------------------------------------------ radios
    def link_up(self, a, b, radio: RadioSpec) -> bool:
        """Can ``a`` and ``b`` (rovers or stations) talk on ``radio`` right now?

        Same rule as :meth:`links`, in plain Python for one pair (polled every step by
        transfers, where numpy's per-call cost would dominate)."""
        pa, pb = a.antenna_position(), b.antenna_position()
        if math.dist(pa, pb) > radio.range:
            return False
        if self._ray(pa, pb)[0] >= 0:  # the terrain is in the way
            return False
        return not (radio.dropout > 0 and self._radio_rng.random() < radio.dropout)

    def _ray(self, a, b):
        return self._ray_batch([a], [b], collisionFilterMask=TERRAIN_GROUP)[0]

    def links(self, pairs: Sequence[tuple], radio: RadioSpec) -> np.ndarray:
        """(N,) bool link state for many pairs in one batched raycast."""
        if not pairs:
            return np.zeros(0, dtype=bool)
        pa = antenna_array([p[0] for p in pairs])
        pb = antenna_array([p[1] for p in pairs])
        up = np.linalg.norm(pa - pb, axis=1) <= radio.range
        if up.any():
            idx = np.flatnonzero(up)
            up[idx] = rays_clear(self.client, pa[idx], pb[idx])
        if radio.dropout > 0:
            up &= self._radio_rng.random(len(up)) >= radio.dropout
        return up

    def exchange(self, a, b, radio: RadioSpec, nbytes: float) -> Transfer:
        """Start sending ``nbytes`` between ``a`` and ``b``; it advances with each step while
        the link is up (check ``transfer.done`` / ``t_done``)."""
        transfer = Transfer(a, b, radio, nbytes, self.time)
        self.transfers.append(transfer)
        return transfer

    def _advance_transfers(self, dt: float) -> None:
        active = [t for t in self.transfers if not t.done]
        if not active:
            self.transfers = []
            return
        for tr in active:
            tr.advance(self.time, dt, self.link_up(tr.a, tr.b, tr.radio))
        self.transfers = [t for t in self.transfers if not t.done]

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        client = getattr(self, "client", None)
        if client is not None:
            with contextlib.suppress(Exception):
                client.resetSimulation()
            with contextlib.suppress(Exception), _stdout_to_stderr():
                client.disconnect()
            self.client = None

    def __enter__(self) -> PhysicsWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()
