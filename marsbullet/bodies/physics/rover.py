"""One rover in a :class:`~marsbullet.bodies.physics.world.PhysicsWorld`.

The rover owns its controller, watchdogs and sensors; the world calls
:meth:`Rover.before_step` (controller -> wheel motors) and :meth:`Rover.after_step` (read the
pose once, update status, odometry and field mill) around the physics steps. Joints are found
by name (:mod:`marsbullet.bodies.physics.urdf`), never by hard-coded index.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from marsbullet.bodies.physics.control import (
    ARRIVED,
    DRIVING,
    FELL,
    IDLE,
    LOST,
    RECOVER_TILT_SLACK,
    RESERVE,
    STUCK,
    TIPPED,
    DiffDrive,
    DriveLimits,
    FollowerGains,
    PurePursuit,
    Watchdog,
)
from marsbullet.bodies.physics.frames import Pose, rotate, tilt_of, wrap_angle, yaw_of
from marsbullet.bodies.physics.kinematic import (
    BELLY_MARGIN,
    FULL_HOLD,
    advance,
    belly_clearance,
    footprint_radius,
    terrain_pose,
)
from marsbullet.bodies.physics.radio import BODY_GROUP
from marsbullet.bodies.physics.sensors import MillSensor, Odometry
from marsbullet.bodies.physics.urdf import RoverModel
from marsbullet.terrain.traversability import stability

FALL_DEPTH = 0.5  # [m] below the terrain surface = fell through it (tunnelling)
_ZERO = (0.0, 0.0, 0.0)
# The rover's own track (breadcrumbs of ground it has crossed): recoveries reverse along it
TRACK_STEP = 0.2  # [m] between breadcrumbs
TRACK_LENGTH = 100  # breadcrumbs kept (20 m)
TILT_HISTORY = 10.0  # [s] of tilt kept for the lost-rover record
# A parked rover counts as at rest (may be frozen, PhysicsConfig.freeze_parked) once its base
# moved slower than these for REST_PERIODS control periods in a row
REST_SPEED = 0.005  # [m/s]
REST_TURN = 0.02  # [rad/s]
REST_PERIODS = 10
# the states a control period is counted under (cost.py)
KINEMATIC, PARKED, FROZEN = "kinematic", "parked", "frozen"


class Rover:
    def __init__(
        self,
        world,
        index: int,
        body: int,
        model: RoverModel,
        limits: DriveLimits,
        gains: FollowerGains,
        mill: MillSensor | None,
        odometry: Odometry,
        antenna_extension: float,
        name: str,
    ) -> None:
        c = world.client
        self.world, self.index, self.body, self.model, self.name = world, index, body, model, name
        self.limits, self.gains = limits, gains
        joints = {c.getJointInfo(body, j)[1].decode(): j for j in range(c.getNumJoints(body))}
        self._wheels = [joints[n] for n in model.left + model.right]
        self._n_left = len(model.left)
        self._forces = [model.max_wheel_torque] * len(self._wheels)
        # getBasePositionAndOrientation reports the base's centre of mass; keep the offset
        # to recover the URDF base-link frame (the axle centre).
        self._com = tuple(c.getDynamicsInfo(body, -1)[3])
        self._mill_from_com = tuple(
            m - o for m, o in zip(model.mill_offset, self._com, strict=True)
        )
        self._get_pose = c.getBasePositionAndOrientation  # bound once (hot path)
        self._set_motors = c.setJointMotorControlArray
        self._velocity_control = world.pb.VELOCITY_CONTROL
        self._can_sleep = world.config.sleep_parked
        cfg = world.config
        # the levers of fidelity "adaptive" (config.py); all off under fidelity "full"
        self._adaptive = cfg.adaptive
        self._freeze = cfg.adaptive and cfg.freeze_parked
        self._kin_moves = cfg.adaptive and cfg.kinematic_manoeuvres
        # the PyBullet body of a kinematic rover is left where it is (out of collision and
        # asleep, nothing moves it) and put at the kinematic pose only when it rejoins physics
        self._defer_sync = cfg.adaptive and cfg.skip_idle_physics and not cfg.gui
        self.drive = DiffDrive(model.wheel_radius, model.track, model.max_wheel_speed, limits)
        self.follower = PurePursuit(gains, limits.max_speed)
        self.watchdog = Watchdog(gains)
        self.mill = mill
        self.odometry = odometry
        self.antenna_extension = antenna_extension
        self.status = IDLE
        self.fault = ""
        self.distance = 0.0  # [m] driven over ground (xy)
        self._manual: tuple[float, float] | None = None
        self._last_wheels: tuple[float, float] | str | None = None
        self.pose = self._read_pose()
        self.odometry.reset(self.pose)
        # fidelity "adaptive" (kinematic.py): driven kinematically while this is True
        self.kinematic = False
        self.kinematic_time = 0.0  # [s] of simulated time driven kinematically
        self.full_drive_time = 0.0  # [s] driving (status driving) with full physics
        self._full_since = -math.inf  # [s] when full physics last took over
        self._next_pose: Pose | None = None  # the kinematic pose at the end of this period
        self._body_stale = False  # the PyBullet body lags the kinematic pose (deferred sync)
        # parked out of the contact world (PhysicsConfig.freeze_parked): the base pose PyBullet
        # held when it froze, put back exactly when it rejoins
        self.frozen = False
        self._frozen_at: tuple | None = None
        self._rest = 0  # control periods in a row at rest while parked
        self.mode = PARKED  # what the last control period simulated it as (cost.py)
        self.cause = "rough"  # set by the world: why it may not be kinematic ("near", "rough")
        self._next_q = self._q
        self._slope = 0.0  # rise over run along the heading under the kinematic pose
        self._set_joint = c.resetJointState
        self._reset_base = c.resetBasePositionAndOrientation
        self._reset_velocity = c.resetBaseVelocity
        self._links = list(range(-1, c.getNumJoints(body)))
        # tip-over edges of the support polygon about the rover's centre of mass (URDF)
        # [m] a disc about the base origin holding wheels, caster and chassis: the world's
        # swept-footprint test (could two rovers touch within a control period?)
        self.reach = max(
            [footprint_radius(model.supports, model.wheel_radius)]
            + [math.hypot(x, y) for x, y, _ in model.belly]
        )
        self.tip = stability(model)
        self.stability = 1.0  # weakest edge's remaining share of its static tip angle
        self.track: deque[tuple[float, float]] = deque([self.pose.xy], maxlen=TRACK_LENGTH)
        periods = max(1, round(TILT_HISTORY / world.config.control_period))
        self.tilt_history: deque[float] = deque(maxlen=periods)  # [rad], one per period
        self._reverse: PurePursuit | None = None  # reversing along the track (recover)
        self._reverse_until = 0.0  # [s] world time a recovery gives up
        self._reverse_floor = 0.0  # share of the static angle under which a recovery stops

    @property
    def out(self) -> bool:
        """Out of the mission for good (tipped over, or fell through the terrain)."""
        return self.status in LOST

    @property
    def reversing(self) -> bool:
        return self._reverse is not None

    # ------------------------------------------------------------------ commands
    def follow(self, waypoints: Sequence[Sequence[float]]) -> None:
        """Drive through world-metre waypoints (x, y); status becomes ``driving``."""
        if self.out:
            return
        pts = [tuple(map(float, p[:2])) for p in waypoints]
        self._manual = None
        self._end_reverse()
        if not pts:
            self.stop()
            return
        self.follower.set_path(self.pose.xy, pts)
        self.watchdog.reset(self.world.time, self.follower.remaining(self.pose))
        self.status = DRIVING

    def command(self, v: float, omega: float) -> None:
        """Direct (v [m/s], omega [rad/s]) command, still through the rate limits."""
        if not self.out:
            self._end_reverse()
            self._manual = (float(v), float(omega))
            self.status = DRIVING

    def stop(self) -> None:
        self._manual = None
        self._end_reverse()
        if not self.out:
            self.status = IDLE

    def track_back(self, distance: float) -> list[tuple[float, float]]:
        """Breadcrumbs of the rover's own track, newest first, covering up to ``distance`` m
        behind it (empty when it has not driven yet)."""
        pts, run = [], 0.0
        last = self.pose.xy
        for p in reversed(self.track):
            step = math.hypot(p[0] - last[0], p[1] - last[1])
            if step < 1e-6:
                continue
            if run + step > distance:
                f = (distance - run) / step
                pts.append((last[0] + f * (p[0] - last[0]), last[1] + f * (p[1] - last[1])))
                break
            pts.append(p)
            run += step
            last = p
        return pts

    def recover(self, distance: float, speed: float, timeout: float) -> bool:
        """Reverse along the rover's own track (ground it has crossed, never blind) for up to
        ``distance`` m at ``speed`` m/s, or ``timeout`` s; status ``driving`` until done, then
        ``arrived`` (or ``stuck`` when even that fails). False: no track to reverse along."""
        if self.out:
            return False
        pts = self.track_back(distance)
        if not pts or math.dist(pts[-1], self.pose.xy) < 0.1:
            return False
        self._manual = None
        self._reverse = PurePursuit(self.gains, speed)
        self._reverse.set_path(self.pose.xy, pts)
        self._reverse_until = self.world.time + timeout
        self._reverse_floor = min(self.stability, RESERVE) - RECOVER_TILT_SLACK
        self.watchdog.reset(self.world.time, self._reverse.remaining(self._flipped()))
        self.status = DRIVING
        return True

    def _flipped(self) -> Pose:
        p = self.pose
        return p._replace(yaw=wrap_angle(p.yaw + math.pi))

    def _end_reverse(self) -> None:
        """Forget the breadcrumbs reversed over: a second recovery goes on further back."""
        if self._reverse is None:
            return
        self._reverse = None
        here = self.pose.xy
        track = self.track
        # walk back along the track while the crumb before is nearer: the ones passed go
        while len(track) > 1 and math.dist(track[-2], here) <= math.dist(track[-1], here):
            track.pop()
        while len(track) > 1 and math.dist(track[-1], here) < TRACK_STEP:
            track.pop()
        if not self.track or math.dist(self.track[-1], here) >= TRACK_STEP:
            self.track.append(here)

    # ------------------------------------------------------------------ stepping
    def before_step(self, dt: float, ground_ok: int = 0, threat: bool = False) -> None:
        """Controller -> wheel motors for the coming control period. ``ground_ok`` (fidelity
        "adaptive"): no other body near and the ground benign, 1 smooth (level 1), 2 rougher,
        so a rover driving along its path may be moved kinematically instead (0: it may not,
        for the reason in :attr:`cause`). ``threat``: a moving rover could reach it within
        the period, so it may not stand frozen."""
        if self.frozen:
            if self.status != DRIVING and not threat:
                self.mode = FROZEN
                return
            self._thaw()
        if self.status == DRIVING and self._reverse is not None:
            v, w, arrived = self._reverse.command(self._flipped())
            v = -v  # the follower steers the tail along the track
            if arrived or self.world.time >= self._reverse_until:
                self.status, v, w = ARRIVED, 0.0, 0.0
                self._end_reverse()
        elif self.status == DRIVING and self._manual is not None:
            v, w = self._manual
        elif self.status == DRIVING:
            v, w, arrived = self.follower.command(self.pose)
            if arrived:
                self.status = ARRIVED
        else:
            v = w = 0.0
        left, right = self.drive.wheel_speeds(v, w, dt)
        # wheels still turning after a stop (the rate limits ramp down), or fidelity "full"
        mode = "full:stopping" if self._adaptive else "full:fidelity"
        if self._adaptive and self.status == DRIVING:
            moves = self._kin_moves
            if self._manual is not None and not moves:
                mode = "full:manoeuvre"
            elif self._reverse is not None and not moves:
                mode = "full:recovery"
            elif ground_ok <= 0:
                mode = "full:" + self.cause
            elif v <= 0.0 and not moves:  # v < 0: reversing; v = 0: turning on the spot
                mode = "full:turn"
            elif self.kinematic or self.world.time - self._full_since >= FULL_HOLD:
                if self._kinematic_step(dt, rough=ground_ok == 2):
                    self.mode = KINEMATIC
                    return
                mode = "full:rock"
            else:
                mode = "full:settle"
        if self.kinematic:
            if self._freeze and self.status != DRIVING and not threat:
                # stopped on the benign ground it was driving kinematically: stand there
                self._freeze_body()
                self.mode = FROZEN
                return
            self._to_full(left, right)
        if left == right == 0.0 and self.status != DRIVING:
            self._brake()
            self.mode = PARKED
            if self._freeze and not threat:
                self._settle_or_freeze()
            return
        self.mode = mode
        if (left, right) != self._last_wheels:
            if self._last_wheels == "brake" and self._can_sleep:
                # a parked rover may be asleep: wake it, or it would ignore the new command
                self.world.client.changeDynamics(
                    self.body, -1, activationState=self.world.pb.ACTIVATION_STATE_WAKE_UP
                )
            n = self._n_left
            targets = [left] * n + [right] * (len(self._wheels) - n)
            self._set_motors(
                self.body,
                self._wheels,
                self._velocity_control,
                targetVelocities=targets,
                forces=self._forces,
            )
            self._last_wheels = (left, right)

    # ------------------------------------------------------------------ frozen while parked
    def _settle_or_freeze(self) -> None:
        """Count the periods a braked rover has stood at rest; freeze it after REST_PERIODS
        (one fallen through the terrain at once: nothing holds it)."""
        if self.status == FELL:
            self._freeze_body()
            return
        lin, ang = self.world.client.getBaseVelocity(self.body)
        still = (
            lin[0] * lin[0] + lin[1] * lin[1] + lin[2] * lin[2] < REST_SPEED * REST_SPEED
            and ang[0] * ang[0] + ang[1] * ang[1] + ang[2] * ang[2] < REST_TURN * REST_TURN
        )
        self._rest = self._rest + 1 if still else 0
        if self._rest >= REST_PERIODS:
            self._freeze_body()

    def _freeze_body(self) -> None:
        """Out of the contact world where it stands: no collisions, asleep, never woken by
        PyBullet (a sleeping rover on the terrain keeps its contacts: _to_kinematic)."""
        if self.kinematic:  # already out of collision and asleep
            self._sync_body()
            self.kinematic = False
        else:
            self._leave_contacts()
        self.drive.reset()
        self._frozen_at = self._get_pose(self.body)
        self.frozen = True
        self._rest = 0
        self._last_wheels = None

    def _thaw(self) -> None:
        """Back into the contact world at the exact pose it froze at, at rest; the motors (or
        the brake) are sent afresh."""
        c = self.world.client
        position, q = self._frozen_at
        self._reset_base(self.body, position, q)
        self._reset_velocity(self.body, _ZERO, _ZERO)
        for joint in self._wheels:
            self._set_joint(self.body, joint, c.getJointState(self.body, joint)[0], 0.0)
        self._join_contacts()
        # no hold in full physics after it (unlike a hand-back from kinematic driving): it
        # stands where the contacts (or the terrain, for a kinematic stop) left it at rest
        self.frozen = False
        self._last_wheels = None

    def _leave_contacts(self) -> None:
        """Out of every collision and asleep for good: no contacts, (almost) no solver work."""
        c, pb = self.world.client, self.world.pb
        for link in self._links:
            c.setCollisionFilterGroupMask(self.body, link, 0, 0)
        c.changeDynamics(self.body, -1, activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING)
        c.changeDynamics(self.body, -1, activationState=pb.ACTIVATION_STATE_SLEEP)
        c.changeDynamics(self.body, -1, activationState=pb.ACTIVATION_STATE_DISABLE_WAKEUP)

    def _join_contacts(self) -> None:
        """Back into the collision world, awake (and never sleeping unless parked rovers may)."""
        c, pb = self.world.client, self.world.pb
        for link in self._links:
            c.setCollisionFilterGroupMask(self.body, link, BODY_GROUP, -1)
        c.changeDynamics(self.body, -1, activationState=pb.ACTIVATION_STATE_ENABLE_WAKEUP)
        if not self._can_sleep:
            c.changeDynamics(self.body, -1, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING)
        c.changeDynamics(self.body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP)

    def _brake(self) -> None:
        """Parking brake: hold the wheels' current angles (a zero-velocity servo creeps)."""
        if self._last_wheels == "brake":
            return
        c = self.world.client
        angles = [s[0] for s in c.getJointStates(self.body, self._wheels)]
        self._set_motors(
            self.body,
            self._wheels,
            self.world.pb.POSITION_CONTROL,
            targetPositions=angles,
            forces=self._forces,
        )
        self._last_wheels = "brake"

    def after_step(self, t: float) -> None:
        if self.frozen:  # nothing moved: pose, stability, track and faults stand as they were
            self.tilt_history.append(self.pose.tilt)
            return
        last = self.pose
        if self.kinematic:
            pose = self._next_pose
            self.pose, self._q = pose, self._next_q
            self.kinematic_time += self.world.config.control_period
        else:
            self.pose = pose = self._read_pose()
            if self.status == DRIVING:
                self.full_drive_time += self.world.config.control_period
        self.distance += math.hypot(pose.x - last.x, pose.y - last.y)
        self.odometry.update(pose)
        self.stability = self.tip.weakest_share(self._q)
        self.tilt_history.append(pose.tilt)
        if self._reverse is None:
            crumb = self.track[-1]
            if (pose.x - crumb[0]) ** 2 + (pose.y - crumb[1]) ** 2 >= TRACK_STEP * TRACK_STEP:
                self.track.append(pose.xy)
        if not self.out:
            self._check_faults(t, pose)
        if self.status == DRIVING and self._manual is None:
            # progress as of the controller's last look (one control period old: cheap)
            follower = self._reverse or self.follower
            if self.watchdog.stuck(t, follower.last_remaining):
                self.status, self.fault = STUCK, "no progress"
                self._end_reverse()

    def _check_faults(self, t: float, pose: Pose) -> None:
        ground = self.world.heightfield.height_xy(pose.x, pose.y)
        if pose.z < ground - FALL_DEPTH:
            self.status, self.fault = FELL, "fell through the terrain"
        elif not self.world.frame_contains(pose.xy):
            self.status, self.fault = STUCK, "left the map"
        elif self.watchdog.tipped(t, self.stability):
            self.status, self.fault = TIPPED, f"tipped over at {math.degrees(pose.tilt):.0f} deg"
        elif self.watchdog.tilt_limit(t, self.stability, RESERVE) and self.status == DRIVING:
            # tilt fault protection: stop before the margin is gone (the supervisor recovers
            # along the track, ground it has crossed: a recovery goes on however tilted)
            if self._manual is None and self._reverse is None:
                self.status, self.fault = STUCK, "tilt limit"
            elif self._reverse is not None and self.stability < self._reverse_floor:
                self.status, self.fault = STUCK, "tilt limit while recovering"
                self._end_reverse()

    # ------------------------------------------------------------------ kinematic driving
    def _kinematic_step(self, dt: float, rough: bool) -> bool:
        """Advance the pose one control period at the rate-limited (v, omega), on the terrain,
        and keep the sleeping PyBullet body there (so nothing can drive into a stale ghost).
        False, with nothing changed, where the chassis would come near a rock (checked on
        ``rough`` ground; level-1 relief has no rocks): the contact dynamics decide there."""
        p = self.pose
        x, y, yaw = advance(p.x, p.y, p.yaw, self.drive.v, self.drive.w, dt, self._slope)
        m = self.model
        height = self.world.heightfield.height_xy
        z, q, tilt, slope = terrain_pose(height, m.supports, x, y, yaw, m.wheel_radius)
        if rough and belly_clearance(height, m.belly, x, y, z, q) < BELLY_MARGIN:
            return False
        if not self.kinematic:
            self._to_kinematic()
        # pose and orientation take effect in after_step, with the simulated rovers'
        self._next_q, self._slope = q, slope
        self._next_pose = Pose(x, y, z, yaw, tilt)
        if self._defer_sync:
            self._body_stale = True
            return True
        ox, oy, oz = rotate(q, self._com)
        self._reset_base(self.body, (x + ox, y + oy, z + oz), q)
        self._reset_velocity(self.body, _ZERO, _ZERO)  # gravity must not build up a fall
        return True

    def _sync_body(self) -> None:
        """Put a kinematic rover's PyBullet body at its kinematic pose (deferred sync), at rest."""
        if not self._body_stale:
            return
        p, q = self.pose, self._q
        ox, oy, oz = rotate(q, self._com)
        self._reset_base(self.body, (p.x + ox, p.y + oy, p.z + oz), q)
        self._reset_velocity(self.body, _ZERO, _ZERO)
        self._body_stale = False

    def _to_kinematic(self) -> None:
        """Hand over to kinematic driving: motors off, the body at rest, out of every collision
        and asleep, so it costs no contacts and (almost) no solver work. PyBullet's sleeping
        alone does not do it: a sleeping rover on the terrain keeps its contacts (measured)."""
        c = self.world.client
        self._set_motors(
            self.body,
            self._wheels,
            self._velocity_control,
            targetVelocities=[0.0] * len(self._wheels),
            forces=[0.0] * len(self._wheels),
        )
        # the base is put at rest by every kinematic step; the wheels stop here
        for joint in self._wheels:
            self._set_joint(self.body, joint, c.getJointState(self.body, joint)[0], 0.0)
        self._leave_contacts()
        self.kinematic = True
        self._last_wheels = None

    def _to_full(self, left: float, right: float) -> None:
        """Hand back to full physics at the kinematic pose, moving as it was: base velocity
        along the heading and the wheels spinning at the commanded rates."""
        c = self.world.client
        self._sync_body()
        p, v = self.pose, self.drive.v
        run = v / math.sqrt(1.0 + self._slope * self._slope)
        c.resetBaseVelocity(
            self.body,
            [run * math.cos(p.yaw), run * math.sin(p.yaw), run * self._slope],
            [0.0, 0.0, self.drive.w],
        )
        n = self._n_left
        for k, joint in enumerate(self._wheels):
            angle = c.getJointState(self.body, joint)[0]
            self._set_joint(self.body, joint, angle, left if k < n else right)
        self._join_contacts()
        self.kinematic = False
        self._full_since = self.world.time
        self._last_wheels = None  # re-send the motors (their forces were zeroed)

    # ------------------------------------------------------------------ geometry
    def _read_pose(self) -> Pose:
        com, q = self._get_pose(self.body)
        ox, oy, oz = rotate(q, self._com)
        self._q = q
        return Pose(com[0] - ox, com[1] - oy, com[2] - oz, yaw_of(q), tilt_of(q))

    def _frame_point(self, offset: tuple[float, float, float]) -> tuple[float, float, float]:
        dx, dy, dz = rotate(self._q, offset)
        p = self.pose
        return (p.x + dx, p.y + dy, p.z + dz)

    def mill_position(self, fresh: bool = False, at: float = 0.0) -> tuple[float, float, float]:
        """World position [m] of the field mill frame (``fresh``: read PyBullet now, between
        control steps, instead of using the pose of the last control step; a kinematic rover
        whose body is not synced is read on its kinematic step, ``at`` of the way along)."""
        if not fresh:
            return self._frame_point(self.model.mill_offset)
        if self.kinematic and self._defer_sync:
            return self._mill_along(at)
        com, q = self._get_pose(self.body)
        dx, dy, dz = rotate(q, self._mill_from_com)
        return (com[0] + dx, com[1] + dy, com[2] + dz)

    def _mill_along(self, at: float) -> tuple[float, float, float]:
        """The mill between this period's kinematic start and end poses (linear in position:
        a period moves it 2 cm)."""
        a = self._frame_point(self.model.mill_offset)
        nxt = self._next_pose
        if nxt is None or at <= 0.0:
            return a
        dx, dy, dz = rotate(self._next_q, self.model.mill_offset)
        b = (nxt.x + dx, nxt.y + dy, nxt.z + dz)
        return (a[0] + at * (b[0] - a[0]), a[1] + at * (b[1] - a[1]), a[2] + at * (b[2] - a[2]))

    @property
    def orientation(self) -> tuple[float, float, float, float]:
        """The base's orientation quaternion (x, y, z, w) at the last control step."""
        return self._q

    def antenna_position(self) -> tuple[float, float, float]:
        """World position [m] of the antenna tip (plus any telescopic extension)."""
        x, y, z = self.model.antenna_offset
        return self._frame_point((x, y, z + self.antenna_extension))

    @property
    def cell(self) -> tuple[int, int]:
        """The map cell under the rover (= GridFrame.world_to_cell, without numpy: polled
        often); off the map, on the terrain's apron (world.APRON), the nearest edge cell, so
        the brain is only ever told of cells it has."""
        f = self.world.frame
        s = f.cell_size
        x, y = int(self.pose.x // s), int(self.pose.y // s)
        return (min(max(x, 0), f.width - 1), min(max(y, 0), f.height - 1))

    @property
    def estimated_pose(self) -> Pose:
        """Pose from odometry (equals :attr:`pose` without odometry noise)."""
        return self.odometry.estimate

    def record(self) -> dict:
        """JSON-able state summary."""
        return {
            "name": self.name,
            "status": self.status,
            "fault": self.fault,
            "pose": {k: round(v, 6) for k, v in self.pose.as_dict().items()},
            "cell": list(self.cell),
            "distance": round(self.distance, 6),
            "stability": round(self.stability, 4),
            "mill_samples": 0 if self.mill is None else len(self.mill.readings),
        }


class Station:
    """A fixed base station with an antenna (radio endpoint)."""

    def __init__(self, body: int, antenna: tuple[float, float, float], name: str) -> None:
        self.body, self.name = body, name
        self._antenna = antenna

    def antenna_position(self) -> tuple[float, float, float]:
        return self._antenna


def antenna_array(nodes: Sequence) -> np.ndarray:
    return np.array([n.antenna_position() for n in nodes], dtype=np.float64).reshape(-1, 3)
