"""Physics settings, checked at construction (dm_control style).

Defaults (measured on this machine, docs/physics.md "Accuracy guards"): dt 1/40 s with 50
solver iterations passes every accuracy guard against the dt 1/60 reference (hazard trials,
straight drive, a 90-degree turn on the spot - which needs >= 45 iterations -, a parked
rover); a control period of 4 physics steps (10 Hz) keeps the Python side of a step small,
and the world still samples the 20 Hz field mill exactly between control steps (0.05 s = 2 steps).
The levers of adaptive fidelity (frozen parked rovers, the swept-footprint test, kinematic
manoeuvres, no step when nothing is in the contact world) are docs/physics.md "Fidelity".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from marsbullet.bodies.physics.kinematic import KINEMATIC_LEVEL
from marsbullet.core.errors import InputError

MARS_GRAVITY = 3.711  # [m/s^2] ESA fact sheet
PHYSICS_DT = 1.0 / 40.0  # [s]
SOLVER_ITERATIONS = (
    50  # the 90-degree turn-on-the-spot guard needs >= 45 at dt 1/40 (docs/physics.md)
)
CONTACT_ERP = None  # [-] None: PyBullet's own (see PhysicsConfig.contact_erp)
CONTROL_PERIOD = 4.0 / 40.0  # [s] 10 Hz (MER-class rovers steer at ~8 Hz); mills keep 20 Hz
# A body may move at most this share of the wheel radius per physics substep before contacts
# risk tunnelling (so speed*dt/substeps is bounded at config time).
TUNNEL_FRACTION = 0.25
#: Finest physics step and control period [s]: 1 kHz, 4x PyBullet's own 240 Hz. Below it a run's
#: cost grows without bound (a 1e-9 s step would never end) and buys no accuracy we use.
MIN_PHYSICS_DT = 1e-3
#: Longest control period [s]: a rover steered less often than this is not being controlled.
MAX_CONTROL_PERIOD = 10.0
#: The settings that act only under fidelity "adaptive" (a fidelity "full" run, such as the
#: hazard trials of ``marsbullet calibrate``, is the same whatever they are)
ADAPTIVE_LEVERS = ("freeze_parked", "near_rule", "kinematic_manoeuvres", "skip_idle_physics")
#: The four levers off: adaptive fidelity as it was before them, byte for byte
#: (``PhysicsConfig(fidelity="adaptive", **LEVERS_OFF)``)
LEVERS_OFF = {
    "freeze_parked": False,
    "near_rule": "gap",
    "kinematic_manoeuvres": False,
    "skip_idle_physics": False,
}


@dataclass(frozen=True)
class PhysicsConfig:
    physics_dt: float = PHYSICS_DT  # [s]
    control_period: float = CONTROL_PERIOD  # [s], a whole multiple of physics_dt
    solver_iterations: int = SOLVER_ITERATIONS
    substeps: int = 1  # PyBullet numSubSteps per physics step
    # Share of a contact's penetration the solver removes per step (Bullet's erp2): at dt 1/30
    # PyBullet's default lets a landing wheel sink ~1 cm and climb back over ~3 s.
    contact_erp: float | None = CONTACT_ERP
    gravity: float = MARS_GRAVITY  # [m/s^2]
    terrain_friction: float = 1.0  # multiplies the wheels' 0.7 (Bullet multiplies frictions)
    gui: bool = False
    # PyBullet's TinyRenderer keeps a render mesh of the heightfield (~0.7 KB per height
    # vertex, measured): turn it off for headless sweeps that never call getCameraImage.
    renderer: bool = False
    # Wheels as Bullet's smooth implicit cylinder instead of PyBullet's default tessellated
    # convex hull of the URDF cylinder (URDF_USE_IMPLICIT_CYLINDER).
    implicit_cylinders: bool = False
    # Let Bullet put a parked (braked, at rest for 2 s) rover to sleep: it costs no contacts
    # or solver rows until it is commanded to drive again or something touches it.
    sleep_parked: bool = True
    # "full": every rover is simulated with contacts all the time. "adaptive": a rover driving
    # forward on ground of hazard level <= kinematic_level, with no other body near, is moved
    # kinematically along its path (kinematic.py; docs/physics.md "Fidelity").
    fidelity: Literal["full", "adaptive"] = "full"
    kinematic_level: int = KINEMATIC_LEVEL
    # The levers of fidelity "adaptive" that make physics cost only where contact matters
    # (docs/physics.md, "Cost of physics"); each is off under fidelity "full", and all four off
    # give the adaptive fidelity of before they existed (the knob table compares them):
    # a parked rover at rest, with no moving rover able to reach it, leaves the contact world
    # (frozen: no collisions, no dynamics, no PyBullet call) until it is commanded or reachable
    freeze_parked: bool = True
    # "swept": kinematic unless another body's footprint could touch this one's before the next
    # check (footprint radii plus a control period at both rovers' top speeds); "gap": no other
    # body within kinematic.NEAR_GAP (1.5 m)
    near_rule: Literal["gap", "swept"] = "swept"
    # on benign ground, turns on the spot along the path, the supervisor's direct commands and
    # reversing along the track are moved kinematically too (diff-drive kinematics are exact
    # there); False: only driving forward along the path is. Off by default: with it on, 2 of
    # the 72 stall-check runs ended stalled (a 5-rover traffic jam, a lone rover stranded while
    # recovering) that complete with it off (docs/physics.md, "Cost of physics")
    kinematic_manoeuvres: bool = False
    # no stepSimulation in a period where no body is in the contact world (every rover frozen,
    # kinematic or gone): nothing there could move
    skip_idle_physics: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.physics_dt) and MIN_PHYSICS_DT <= self.physics_dt <= 0.1):
            raise InputError(
                "physics_dt", f"must be in [{MIN_PHYSICS_DT:g}, 0.1] s, got {self.physics_dt}"
            )
        if not (
            math.isfinite(self.control_period)
            and MIN_PHYSICS_DT <= self.control_period <= MAX_CONTROL_PERIOD
        ):
            raise InputError(
                "control_period",
                f"must be in [{MIN_PHYSICS_DT:g}, {MAX_CONTROL_PERIOD:g}] s, "
                f"got {self.control_period}",
            )
        n = self.control_period / self.physics_dt
        if n < 1 - 1e-9 or abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise InputError(
                "control_period",
                f"{self.control_period:g} s is not a whole multiple of the physics step "
                f"{self.physics_dt:g} s",
            )
        for name in ("solver_iterations", "substeps", "kinematic_level"):
            if isinstance(getattr(self, name), bool):  # a bool is an int to Python, not here
                raise InputError(name, f"must be an integer, got {getattr(self, name)!r}")
        if not (math.isfinite(self.terrain_friction) and 0.0 < self.terrain_friction <= 10.0):
            raise InputError(
                "terrain_friction",
                f"must be in (0, 10] (a multiplier), got {self.terrain_friction}",
            )
        for name in ("gui", "renderer", "implicit_cylinders", "sleep_parked"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(name, f"must be true or false, got {getattr(self, name)!r}")
        if not (isinstance(self.solver_iterations, int) and 1 <= self.solver_iterations <= 1000):
            raise InputError("solver_iterations", "must be an integer in 1..1000")
        if not (isinstance(self.substeps, int) and 1 <= self.substeps <= 100):
            raise InputError("substeps", "must be an integer in 1..100")
        if self.contact_erp is not None and not 0.0 < self.contact_erp <= 1.0:
            raise InputError("contact_erp", f"must be in (0, 1], got {self.contact_erp}")
        if self.fidelity not in ("full", "adaptive"):
            raise InputError("fidelity", f"must be full or adaptive, got {self.fidelity!r}")
        if self.near_rule not in ("gap", "swept"):
            raise InputError("near_rule", f"must be gap or swept, got {self.near_rule!r}")
        for name in ("freeze_parked", "kinematic_manoeuvres", "skip_idle_physics"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(name, f"must be true or false, got {getattr(self, name)!r}")
        if not (isinstance(self.kinematic_level, int) and 1 <= self.kinematic_level <= 4):
            raise InputError("kinematic_level", "must be a hazard level in 1..4")
        if not (math.isfinite(self.gravity) and self.gravity > 0):
            raise InputError("gravity", "must be a positive number of m/s^2")

    @property
    def adaptive(self) -> bool:
        return self.fidelity == "adaptive"

    @property
    def steps_per_control(self) -> int:
        return round(self.control_period / self.physics_dt)

    def max_safe_speed(self, wheel_radius: float) -> float:
        """Fastest speed [m/s] that moves < TUNNEL_FRACTION * wheel radius per substep."""
        return TUNNEL_FRACTION * wheel_radius * self.substeps / self.physics_dt

    def check_speed(self, speed: float, wheel_radius: float, field: str = "max_speed") -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(field, f"must be a positive speed in m/s, got {speed}")
        limit = self.max_safe_speed(wheel_radius)
        if speed > limit:
            raise InputError(
                field,
                f"{speed:g} m/s would tunnel through the ground at physics_dt "
                f"{self.physics_dt:g} s (limit {limit:.2f} m/s: lower the speed or the step)",
            )
