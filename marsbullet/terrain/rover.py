"""The rover's description: read and check a rover URDF before PyBullet sees it.

It sits in the terrain layer, below both the traversability map (which takes the rover's
footprint and stability from it) and the physics body (which loads the URDF into PyBullet):
the description is handed to both as data, and neither imports the other for it.

PyBullet reports every load failure as "Cannot load URDF file", so the things a rover needs
are checked here first and reported as :class:`InputError` naming what is wrong. The same
parse gives the controller its geometry: wheel radius from the wheel links' collision
cylinders, track width from the wheel joint origins, motor limits from the joint limits, and
the fixed offsets of the ``field_mill`` and ``antenna`` sensor frames, and the centre of mass
(the stability margins of :mod:`marsbullet.terrain.traversability` need it).

Naming contract: wheel joints are ``continuous``/``revolute`` joints whose names contain
``wheel`` and ``left`` or ``right``; sensor frames are links named ``field_mill`` and
``antenna`` attached to the base by fixed joints.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from marsbullet.core.errors import InputError

FIELD = "urdf"


@dataclass(frozen=True)
class Wheel:
    joint: str
    side: int  # +1 left, -1 right
    xyz: tuple[float, float, float]  # joint origin in the base frame [m]


@dataclass(frozen=True)
class RoverModel:
    """What the physics body needs to know about a rover, read from its URDF."""

    path: Path
    name: str
    wheels: tuple[Wheel, ...]
    wheel_radius: float  # [m]
    track: float  # [m] distance between left and right wheel centres
    max_wheel_speed: float  # [rad/s] joint velocity limit
    max_wheel_torque: float  # [N m] joint effort limit
    mill_offset: tuple[float, float, float]  # field_mill frame in the base frame [m]
    antenna_offset: tuple[float, float, float]  # antenna frame in the base frame [m]
    mass: float  # [kg] sum of link masses
    # base-frame (x, y) of every ground support: wheel axles and sphere casters (the kinematic
    # driving mode rests the rover on the terrain under these)
    supports: tuple[tuple[float, float], ...] = ()
    # base-frame (x, y, z) points on the underside of the base link's collision boxes (3 x 3
    # per box): the belly-clearance check of kinematic driving
    belly: tuple[tuple[float, float, float], ...] = ()
    # base-frame (x, y, z) [m] of the whole rover's centre of mass: the mass-weighted inertial
    # origins of every link, joints at zero (the tip-over angles need it)
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def left(self) -> tuple[str, ...]:
        return tuple(w.joint for w in self.wheels if w.side > 0)

    @property
    def right(self) -> tuple[str, ...]:
        return tuple(w.joint for w in self.wheels if w.side < 0)


def _floats(text: str | None, n: int, what: str) -> tuple[float, ...]:
    if text is None:
        return (0.0,) * n
    try:
        vals = tuple(float(v) for v in text.split())
    except ValueError:
        raise InputError(FIELD, f"{what}: not numbers: {text!r}") from None
    if len(vals) != n:
        raise InputError(FIELD, f"{what}: expected {n} numbers, got {text!r}")
    return vals


def _origin(el: ET.Element) -> tuple[tuple[float, ...], tuple[float, ...]]:
    o = el.find("origin")
    if o is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return _floats(o.get("xyz"), 3, "origin xyz"), _floats(o.get("rpy"), 3, "origin rpy")


def _wheel_radius(link: ET.Element, joint: str) -> float:
    for col in link.findall("collision"):
        cyl = col.find("geometry/cylinder")
        if cyl is None:
            cyl = col.find("geometry/sphere")
        if cyl is not None and cyl.get("radius"):
            return float(cyl.get("radius"))
    raise InputError(FIELD, f"wheel of {joint} needs a cylinder or sphere collision shape")


def _fixed_offset(name: str, joints: dict[str, ET.Element], root: str) -> tuple[float, ...]:
    """Position of link ``name`` in the root frame through a chain of fixed joints."""
    offset = [0.0, 0.0, 0.0]
    link, hops = name, 0
    while link != root:
        j = joints.get(link)
        if j is None or j.get("type") != "fixed":
            raise InputError(FIELD, f"link {name!r} must hang off the base by fixed joints")
        xyz, rpy = _origin(j)
        if any(abs(a) > 1e-9 for a in rpy) and link != name:
            raise InputError(FIELD, f"rotated intermediate frame above {name!r} not supported")
        offset = [a + b for a, b in zip(offset, xyz, strict=True)]
        link = j.find("parent").get("link")
        hops += 1
        if hops > 32:
            raise InputError(FIELD, "joint loop in URDF")
    return tuple(offset)


Mat3 = tuple[tuple[float, float, float], ...]
_IDENTITY: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _rpy_matrix(rpy: tuple[float, ...]) -> Mat3:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    return (
        (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        (-sp, cp * sr, cp * cr),
    )


def _apply(m: Mat3, v: tuple[float, ...]) -> tuple[float, float, float]:
    return (
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    )


def _matmul(a: Mat3, b: Mat3) -> Mat3:
    cols = [_apply(a, (b[0][k], b[1][k], b[2][k])) for k in range(3)]
    return tuple(tuple(cols[k][i] for k in range(3)) for i in range(3))  # type: ignore[return-value]


def _link_frame(
    name: str, joints: dict[str, ET.Element], root: str
) -> tuple[Mat3, tuple[float, float, float]]:
    """Rotation and origin of link ``name`` in the root frame, every joint at zero."""
    chain, link = [], name
    while link != root:
        j = joints[link]
        chain.append(j)
        link = j.find("parent").get("link")
        if len(chain) > 32:
            raise InputError(FIELD, "joint loop in URDF")
    rot, pos = _IDENTITY, (0.0, 0.0, 0.0)
    for j in reversed(chain):  # root first: child = parent * joint origin
        xyz, rpy = _origin(j)
        d = _apply(rot, xyz)
        pos = (pos[0] + d[0], pos[1] + d[1], pos[2] + d[2])
        rot = _matmul(rot, _rpy_matrix(rpy))
    return rot, pos


def _centre_of_mass(
    links: dict[str, ET.Element], joints: dict[str, ET.Element], root: str
) -> tuple[float, float, float]:
    """Mass-weighted inertial origins of all links in the root frame (joints at zero)."""
    total, acc = 0.0, [0.0, 0.0, 0.0]
    for name, link in links.items():
        inertial = link.find("inertial")
        m = float(inertial.find("mass").get("value"))
        rot, pos = _link_frame(name, joints, root)
        local, _ = _origin(inertial)
        at = _apply(rot, local)
        for k in range(3):
            acc[k] += m * (pos[k] + at[k])
        total += m
    return (acc[0] / total, acc[1] / total, acc[2] / total)


def read_rover_urdf(path: str | Path) -> RoverModel:
    """Parse and check ``path``; raise InputError naming the problem."""
    p = Path(path)
    if p.suffix.lower() != ".urdf":
        raise InputError(FIELD, f"expected a .urdf file, got {str(path)!r}")
    if not p.is_file():
        raise InputError(FIELD, f"file not found: {path}")
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        raise InputError(FIELD, f"{p.name} is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise InputError(FIELD, f"{p.name}: root element must be <robot>, got <{root.tag}>")
    links = {el.get("name"): el for el in root.findall("link")}
    if not links:
        raise InputError(FIELD, f"{p.name}: no links")
    if any(el.find("geometry/mesh") is not None for el in root.iter("collision")):
        raise InputError(FIELD, f"{p.name}: use primitive collision shapes, not meshes")
    by_child: dict[str, ET.Element] = {}
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise InputError(FIELD, f"joint {j.get('name')!r} needs <parent> and <child>")
        for end in (parent.get("link"), child.get("link")):
            if end not in links:
                raise InputError(FIELD, f"joint {j.get('name')!r} refers to unknown link {end!r}")
        by_child[child.get("link")] = j
    roots = [n for n in links if n not in by_child]
    if len(roots) != 1:
        raise InputError(FIELD, f"{p.name}: expected one root link, found {roots}")
    base = roots[0]

    wheels, radii, speeds, torques = [], [], [], []
    for child, j in by_child.items():
        name = (j.get("name") or "").lower()
        if "wheel" not in name or j.get("type") not in ("continuous", "revolute"):
            continue
        side = 1 if "left" in name else -1 if "right" in name else 0
        if side == 0:
            raise InputError(FIELD, f"wheel joint {j.get('name')!r} must say left or right")
        if j.find("parent").get("link") != base:
            raise InputError(FIELD, f"wheel joint {j.get('name')!r} must attach to {base!r}")
        xyz, _ = _origin(j)
        wheels.append(Wheel(j.get("name"), side, xyz))
        radii.append(_wheel_radius(links[child], j.get("name")))
        lim = j.find("limit")
        speeds.append(float(lim.get("velocity", "10")) if lim is not None else 10.0)
        torques.append(float(lim.get("effort", "10")) if lim is not None else 10.0)
    if not any(w.side > 0 for w in wheels) or not any(w.side < 0 for w in wheels):
        raise InputError(FIELD, f"{p.name}: needs left and right wheel joints (names with 'wheel')")
    if max(radii) - min(radii) > 1e-6:
        raise InputError(FIELD, f"{p.name}: all wheels must have the same radius")
    if min(radii) <= 0 or min(speeds) <= 0 or min(torques) <= 0:
        raise InputError(FIELD, f"{p.name}: wheel radius, velocity and effort must be positive")
    y_left = [w.xyz[1] for w in wheels if w.side > 0]
    y_right = [w.xyz[1] for w in wheels if w.side < 0]
    track = sum(y_left) / len(y_left) - sum(y_right) / len(y_right)
    if track <= 0:
        raise InputError(FIELD, f"{p.name}: left wheels must be at +y, right wheels at -y")
    for sensor in ("field_mill", "antenna"):
        if sensor not in links:
            raise InputError(FIELD, f"{p.name}: missing sensor link {sensor!r}")
    mass = 0.0
    for name, link in links.items():
        m = link.find("inertial/mass")
        if m is None or float(m.get("value", "0")) <= 0:
            raise InputError(FIELD, f"link {name!r} needs an <inertial> with positive mass")
        mass += float(m.get("value"))
    supports = [(w.xyz[0], w.xyz[1]) for w in wheels]
    for name, j in by_child.items():
        sphere = links[name].find("collision/geometry/sphere")
        if sphere is None or j.get("type") != "fixed" or name in ("field_mill", "antenna"):
            continue
        at = _fixed_offset(name, by_child, base)
        (cx, cy, _), _ = _origin(links[name].find("collision"))
        supports.append((at[0] + cx, at[1] + cy))
    belly = []
    for col in links[base].findall("collision"):
        box = col.find("geometry/box")
        if box is None:
            continue
        (ox, oy, oz), _ = _origin(col)
        sx, sy, sz = _floats(box.get("size"), 3, "box size")
        for fx in (-0.5, 0.0, 0.5):
            for fy in (-0.5, 0.0, 0.5):
                belly.append((ox + fx * sx, oy + fy * sy, oz - 0.5 * sz))
    return RoverModel(
        path=p.resolve(),
        name=root.get("name", p.stem),
        wheels=tuple(sorted(wheels, key=lambda w: w.joint)),
        wheel_radius=radii[0],
        track=track,
        max_wheel_speed=min(speeds),
        max_wheel_torque=min(torques),
        mill_offset=_fixed_offset("field_mill", by_child, base),
        antenna_offset=_fixed_offset("antenna", by_child, base),
        mass=mass,
        supports=tuple(supports),
        belly=tuple(belly),
        com=_centre_of_mass(links, by_child, base),
    )
