"""Where a rover can drive: slope, step and roughness of the heightfield over its footprint.

What rover planners compute (MER/MSL GESTALT, Perseverance ENav; docs/physics.md
"Traversability map"), at every height vertex, over the patch of vertices that holds the
rover's footprint disc:

* ``slope`` [rad]: tilt of the least-squares plane through the patch, ``acos(n_z)``;
* ``roughness`` [m]: standard deviation (RMS) of the heights about that plane;
* ``step`` [m]: max - min of those residuals. Residuals, not raw heights: the plane is the
  slope's, and a 10 deg slope is 0.18 m of raw max - min over a 1 m patch that a wheel just
  rolls up (level-1 cells of the canonical map reach 0.23 m raw, 0.05 m residual);
* ``belly`` [m]: the residual at the patch centre, the ground right under the chassis above
  the plane the wheels rest on (a peak that lifts the rover onto its belly).

The patch is the ``(2n+1) x (2n+1)`` vertices with ``n = ceil(footprint radius / spacing)``:
the vertices of every heightfield square a footprint disc centred on the vertex touches, so it
holds all the ground under the rover. The shipped rover (0.38 m) at 0.5 m spacing: 3 x 3.

Limits follow from the rover's URDF (:class:`RoverLimits`), scaled by ``MARGIN``; the grid
brain gets one value per cell (the worst vertex whose patch lies inside the cell) and a cost
in ticks; the supervisor gets the fine map (:meth:`TraversabilityMap.keep_out_at`) and the
tip-over margins of a body orientation (:class:`Stability`). numpy only: no PyBullet, no
scipy (a physics process imports this).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from marsbullet.core.errors import InputError
from marsbullet.terrain.heightfield import GridFrame, HeightfieldConfig, build_heightfield
from marsbullet.terrain.maps import IMPASSABLE, TerrainMap

if TYPE_CHECKING:
    from marsbullet.terrain.rover import RoverModel

#: Share of a capability the planner may use. Curiosity: static stability ~45 deg, software
#: tilt limit 30 deg (NASA, "Mars Science Laboratory: Curiosity rover, wheels and legs"), 2/3.
MARGIN = 2.0 / 3.0
#: [m] Lateral room the follower needs either side of a cell's centre region: its tracking
#: error plus what the plane fit smooths away at wheel scale. A cell with keep-out ground
#: within it on both sides (a corridor one rover wide) is keep-out: rovers stuck in 4 of 12
#: crossings of such cells and 0 of 12 of open level-3/4 cells (docs/physics.md).
LATERAL_ROOM = 0.5
#: Vertex rows analysed at a time: bounds the residual array on a 2048 x 2048 heightfield.
_CHUNK_ROWS = 128

Crossing = tuple[tuple[float, float], ...]  # per level 1-4: (time ticks, failure-risk ticks)


# --- tip-over: support polygon, static angles, margins ----------------------------------------
@dataclass(frozen=True)
class TipEdge:
    """One edge of the support polygon, counter-clockwise seen from above (the rover's inside
    on the left): a positive rotation of the body about ``direction`` tips it over the edge."""

    start: tuple[float, float]  # base-frame (x, y) [m] of the support the edge starts at
    end: tuple[float, float]
    direction: tuple[float, float]  # unit vector start -> end
    angle: float  # [rad] static tip-over angle about this edge, on flat ground


def support_polygon(supports: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """Convex hull of the support points, counter-clockwise (monotone chain)."""
    pts = sorted(set((float(x), float(y)) for x, y in supports))
    if len(pts) < 3:
        raise InputError("urdf", f"a rover needs 3 or more ground supports, got {len(pts)}")

    def cross(o, a, b) -> float:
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
    hull = lower[:-1] + upper[:-1]
    if len(hull) < 3:
        raise InputError("urdf", "the ground supports are collinear: no support polygon")
    return hull


def _edge_axes(
    com: Sequence[float], ground_z: float, a: tuple[float, float], b: tuple[float, float]
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Unit ``l`` (from the centre of mass to the edge line, perpendicular to it) and
    ``m = edge direction x l``: the tip-over angle of a gravity vector g is atan2(g.m, g.l)."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    norm = math.hypot(ex, ey)
    ex, ey = ex / norm, ey / norm
    px, py, pz = a[0] - com[0], a[1] - com[1], ground_z - com[2]
    along = px * ex + py * ey
    lx, ly, lz = px - along * ex, py - along * ey, pz
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    lx, ly, lz = lx / ln, ly / ln, lz / ln
    return (lx, ly, lz), (ey * lz, -ex * lz, ex * ly - ey * lx)


class Stability:
    """Static tip-over angles of a rover and its remaining margin in a given orientation.

    The supports (wheel axles and casters) touch the ground one wheel radius below the base
    frame (the base frame sits at axle height on flat ground). For each edge of their convex
    hull: ``l`` runs from the centre of mass to the edge, perpendicular to it. The margin is
    the angle, about the edge, from the gravity direction to ``l``: how much more the rover can
    roll about that edge before its centre of mass passes over it (Papadopoulos & Rey's
    force-angle measure, gravity only). On flat ground it is the static angle
    ``atan(horizontal distance to the edge / height of the centre of mass)``; negative means
    over. Pure Python: the supervisor calls it every control period for every rover."""

    def __init__(self, model: RoverModel) -> None:
        hull = support_polygon(model.supports)
        ground = -float(model.wheel_radius)
        self._axes: list[tuple[float, float, float, float, float, float]] = []
        edges = []
        for k, a in enumerate(hull):
            b = hull[(k + 1) % len(hull)]
            (lx, ly, lz), (mx, my, mz) = _edge_axes(model.com, ground, a, b)
            self._axes.append((lx, ly, lz, mx, my, mz))
            n = math.hypot(b[0] - a[0], b[1] - a[1])
            d = ((b[0] - a[0]) / n, (b[1] - a[1]) / n)
            edges.append(TipEdge(a, b, d, math.atan2(-mz, -lz)))  # g = (0, 0, -1)
        self.edges: tuple[TipEdge, ...] = tuple(edges)
        self.static_angle = min(e.angle for e in edges)  # [rad] the rover's static stability

    def margins(self, gx: float, gy: float, gz: float) -> list[float]:
        """Per edge (as :attr:`edges`), the tilt [rad] left about it for gravity (gx, gy, gz)
        in the base frame (any length)."""
        return [
            math.atan2(gx * mx + gy * my + gz * mz, gx * lx + gy * ly + gz * lz)
            for lx, ly, lz, mx, my, mz in self._axes
        ]

    def margins_quat(self, q: Sequence[float]) -> list[float]:
        """:meth:`margins` for a base orientation ``q`` = (x, y, z, w), as PyBullet gives it."""
        x, y, z, w = q
        # gravity (0, 0, -1) in the base frame: minus the third row of R(q)
        return self.margins(
            -2.0 * (x * z - w * y), -2.0 * (y * z + w * x), -(1.0 - 2.0 * (x * x + y * y))
        )

    def min_margin(self, q: Sequence[float]) -> float:
        """Smallest margin [rad] over the edges for orientation ``q`` (x, y, z, w)."""
        return min(self.margins_quat(q))

    def weakest_share(self, q: Sequence[float]) -> float:
        """Smallest remaining share of an edge's static angle for orientation ``q``: 1 upright
        on level ground, 0 at the tipping point, negative beyond it (the tilt protection keeps
        a share of every edge in reserve, so a rover weak nose-down is protected there)."""
        return min(m / e.angle for m, e in zip(self.margins_quat(q), self.edges, strict=True))


@lru_cache(maxsize=16)
def stability(model: RoverModel) -> Stability:
    """The (cached) :class:`Stability` of ``model``."""
    return Stability(model)


def tip_angles(model: RoverModel) -> tuple[TipEdge, ...]:
    """Static tip-over angle per support-polygon edge, with the edge's direction."""
    return stability(model).edges


def stability_margins(model: RoverModel, q: Sequence[float]) -> list[float]:
    """Remaining tilt [rad] about each edge of ``tip_angles(model)`` for orientation ``q``
    (x, y, z, w); below 0 the rover is over that edge."""
    return stability(model).margins_quat(q)


# --- limits from the URDF ---------------------------------------------------------------------
@dataclass(frozen=True)
class RoverLimits:
    """What a footprint may hold, from the rover's geometry (docs/physics.md).

    ``from_model`` derives each limit from the URDF and ``margin``: slope <= margin x static
    stability; belly <= margin x ground clearance; step <= the larger of margin x wheel radius
    (a step a wheel climbs) and spacing x tan(slope limit) (at a vertex spacing wider than the
    wheel a residual rise is a ramp at least one spacing long: its limit is the tilt it gives)."""

    footprint_radius: float  # [m] disc about the base origin holding every support and tyre
    slope: float  # [rad]
    step: float  # [m]
    belly: float  # [m]
    # the geometry the limits came from, for the record
    wheel_radius: float = 0.0  # [m]
    track: float = 0.0  # [m]
    clearance: float = math.inf  # [m] chassis underside above flat ground
    static_stability: float = math.pi / 2  # [rad] smallest static tip-over angle
    margin: float = MARGIN

    @classmethod
    def from_model(cls, model: RoverModel, spacing: float, margin: float = MARGIN) -> RoverLimits:
        if not 0.0 < margin <= 1.0:
            raise InputError("margin", f"must be in (0, 1], got {margin}")
        r = float(model.wheel_radius)
        # base frame at axle height: the underside's lowest point is r + z above flat ground
        clearance = r + min(p[2] for p in model.belly) if model.belly else math.inf
        static = stability(model).static_angle
        slope = margin * static
        return cls(
            # = kinematic.footprint_radius (not imported: no physics body below the terrain)
            footprint_radius=max(math.hypot(x, y) for x, y in model.supports) + r,
            slope=slope,
            step=max(margin * r, spacing * math.tan(slope)),
            belly=margin * clearance,
            wheel_radius=r,
            track=float(model.track),
            clearance=clearance,
            static_stability=static,
            margin=margin,
        )


def patch_half_width(footprint_radius: float, spacing: float) -> int:
    """n of the (2n+1)^2 vertex patch holding a footprint disc of ``footprint_radius``."""
    return max(1, math.ceil(footprint_radius / spacing - 1e-9))


# --- the per-vertex analysis ------------------------------------------------------------------
def analyse_heights(heights: np.ndarray, spacing: float, n: int) -> dict[str, np.ndarray]:
    """Per vertex ``slope`` [rad], ``roughness``, ``step`` and ``belly`` [m] over the
    ``(2n+1)^2`` patch centred on it. Vertices closer than n to the border take the values of
    the nearest vertex with a whole patch (their own would reach off the map)."""
    z = np.asarray(heights, dtype=np.float64)
    side = 2 * n + 1
    if z.ndim != 2 or min(z.shape) < side:
        raise InputError("heights", f"need a 2-D grid of at least {side} x {side} vertices")
    off = np.arange(-n, n + 1, dtype=np.float64) * spacing
    u, v = off[None, :], off[:, None]  # patch x (column) and y (row) offsets [m]
    # the patch is symmetric, so the regressors 1, u, v are orthogonal: the fit is three sums
    suu = side * float(np.sum(off * off))
    rows_out = z.shape[0] - 2 * n
    fields = {k: np.empty((rows_out, z.shape[1] - 2 * n)) for k in ("slope", "rough", "step")}
    belly = np.empty_like(fields["slope"])
    windows = sliding_window_view(z, (side, side))  # [j, i, dy, dx], a view: no copy
    for r0 in range(0, rows_out, _CHUNK_ROWS):
        w = windows[r0 : r0 + _CHUNK_ROWS]
        a = w.mean(axis=(2, 3))
        b = np.einsum("jiyx,x->ji", w, off) / suu  # dz/dx
        c = np.einsum("jiyx,y->ji", w, off) / suu  # dz/dy
        res = w - a[..., None, None] - b[..., None, None] * u - c[..., None, None] * v
        sl = slice(r0, r0 + w.shape[0])
        fields["slope"][sl] = np.arctan(np.hypot(b, c))  # = acos(n_z) of the plane
        fields["rough"][sl] = np.sqrt(np.mean(res * res, axis=(2, 3)))
        fields["step"][sl] = res.max(axis=(2, 3)) - res.min(axis=(2, 3))
        belly[sl] = res[..., n, n]
    out = {k: np.pad(f, n, mode="edge") for k, f in fields.items()}
    return {
        "slope": out["slope"],
        "roughness": out["rough"],
        "step": out["step"],
        "belly": np.pad(belly, n, mode="edge"),
    }


def squeezed_cells(vertex_keep_out: np.ndarray, k: int, n: int, room: int) -> np.ndarray:
    """(H, W) bool: cells whose inner vertices have keep-out ground within ``room`` vertices on
    both sides along an axis (south and north of the inner columns, or west and east of the
    inner rows), inside the cell: a band too narrow to drive with any tracking error. False
    everywhere when the cell has no vertices outside its inner ones (k <= 2n) or room < 1."""
    across_y, across_x = squeeze_by_axis(vertex_keep_out, k, n, room)
    return across_y | across_x


def squeeze_by_axis(
    vertex_keep_out: np.ndarray, k: int, n: int, room: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`squeezed_cells` split: (walls south and north, walls west and east)."""
    h, w = vertex_keep_out.shape[0] // k, vertex_keep_out.shape[1] // k
    inner = _inner(k, n)
    lo, hi = inner.start, inner.stop
    a, b = max(lo - room, 0), min(hi + room, k)
    if room < 1 or a == lo or b == hi:
        none = np.zeros((h, w), dtype=bool)
        return none, none.copy()
    c = vertex_keep_out.reshape(h, k, w, k)  # [cell y, vertex j, cell x, vertex i]
    cols, rows = c[:, :, :, lo:hi], c[:, lo:hi]
    south, north = cols[:, a:lo].any(axis=(1, 3)), cols[:, hi:b].any(axis=(1, 3))
    west, east = rows[:, :, :, a:lo].any(axis=(1, 3)), rows[:, :, :, hi:b].any(axis=(1, 3))
    return south & north, west & east


def _inner(k: int, n: int) -> slice:
    """Vertices of a k-vertex cell row whose n-patch stays inside the cell (all if none)."""
    return slice(n, k - n) if k > 2 * n else slice(0, k)


@dataclass(frozen=True)
class TraversabilityMap:
    """The traversability of one heightfield for one rover: fine (per vertex) and per cell.

    Vertex arrays are ``[j, i]`` (y, x) like ``Heightfield.heights``; cell arrays ``[y, x]``
    like the hazard map. Build with :meth:`from_terrain` (or :meth:`from_heights`)."""

    frame: GridFrame
    spacing: float  # [m] vertex spacing
    patch: int  # n: the footprint patch is (2n+1)^2 vertices
    limits: RoverLimits
    slope: np.ndarray  # [rad] per vertex
    roughness: np.ndarray  # [m]
    step: np.ndarray  # [m]
    belly: np.ndarray  # [m]
    vertex_keep_out: np.ndarray  # bool per vertex
    cell_slope: np.ndarray  # [rad] per cell: the worst inner vertex
    cell_roughness: np.ndarray  # [m]
    cell_step: np.ndarray  # [m]
    cell_belly: np.ndarray  # [m]
    keep_out: np.ndarray  # bool per cell
    squeezed: np.ndarray  # bool per cell: keep-out for want of lateral room (in keep_out)
    hazard: np.ndarray  # (H, W) levels 1-5
    crossing: Crossing  # per level 1-4: (time ticks on level ground, failure-risk ticks); ()
    # when the map was built without them (no cell costs)

    @classmethod
    def from_terrain(
        cls,
        terrain: TerrainMap,
        heightfield_config: HeightfieldConfig | None,
        model: RoverModel,
        crossing: Crossing | None = None,
        margin: float = MARGIN,
    ) -> TraversabilityMap:
        """The map of ``terrain`` as the physics world builds it (``build_heightfield`` with
        ``heightfield_config``; None: its default), for ``model``. ``crossing``: the (time,
        risk) ticks of levels 1-4 the body measured (the physics body's cost table,
        ``bodies.physics.traversability.crossing_terms``), handed in as data; None: a map of
        the ground alone, without :meth:`cell_costs`."""
        hf = build_heightfield(terrain, heightfield_config)
        limits = RoverLimits.from_model(model, hf.spacing, margin)
        return cls.from_heights(hf.heights, hf.frame, hf.spacing, limits, terrain.hazard, crossing)

    @classmethod
    def from_heights(
        cls,
        heights: np.ndarray,
        frame: GridFrame,
        spacing: float,
        limits: RoverLimits,
        hazard: np.ndarray | None = None,
        crossing: Crossing | None = None,
        lateral_room: float = LATERAL_ROOM,
    ) -> TraversabilityMap:
        """From a heights array ``[j, i]`` at ``spacing`` (k = cell_size / spacing vertices per
        cell along each axis, as ``build_heightfield`` lays them out). ``hazard`` None: all
        level 1. ``lateral_room`` [m]: see :data:`LATERAL_ROOM` (0: no squeeze check)."""
        z = np.asarray(heights, dtype=np.float64)
        k = round(frame.cell_size / spacing)
        if k < 1 or z.shape != (frame.height * k, frame.width * k):
            raise InputError(
                "heights",
                f"expected {frame.height * k} x {frame.width * k} vertices "
                f"({k} per {frame.cell_size:g} m cell), got {z.shape}",
            )
        if hazard is None:
            hazard = np.ones((frame.height, frame.width), np.uint8)
        hazard = np.asarray(hazard)
        if hazard.shape != (frame.height, frame.width):
            raise InputError("hazard", f"expected shape {(frame.height, frame.width)}")
        # the measured cost table sits with the physics body (its trials and watchdog): the
        # body hands its terms in; without them the map describes the ground only
        if crossing is not None and len(crossing) != 4:
            raise InputError("crossing", "give (time, risk) ticks for hazard levels 1-4")
        n = patch_half_width(limits.footprint_radius, spacing)
        f = analyse_heights(z, spacing, n)
        blocked = np.repeat(np.repeat(hazard >= IMPASSABLE, k, axis=0), k, axis=1)
        vertex_keep_out = (
            (f["slope"] > limits.slope)
            | (f["step"] > limits.step)
            | (f["belly"] > limits.belly)
            | blocked
        )
        inner = _inner(k, n)

        def per_cell(a: np.ndarray) -> np.ndarray:
            # the worst vertex whose patch lies inside the cell: the cell is judged on its own
            # ground, not on a neighbour's boulder wall (that one is the neighbour's keep-out)
            cells = a.reshape(frame.height, k, frame.width, k)[:, inner, :, inner]
            return cells.max(axis=(1, 3))

        room = math.ceil(lateral_room / spacing - 1e-9) if lateral_room > 0 else 0
        squeezed = squeezed_cells(vertex_keep_out, k, n, room) & (hazard < IMPASSABLE)
        return cls(
            frame=frame,
            spacing=float(spacing),
            patch=n,
            limits=limits,
            slope=f["slope"],
            roughness=f["roughness"],
            step=f["step"],
            belly=f["belly"],
            vertex_keep_out=vertex_keep_out,
            cell_slope=per_cell(f["slope"]),
            cell_roughness=per_cell(f["roughness"]),
            cell_step=per_cell(f["step"]),
            cell_belly=per_cell(f["belly"]),
            keep_out=per_cell(vertex_keep_out) | (hazard >= IMPASSABLE) | squeezed,
            squeezed=squeezed,
            hazard=hazard,
            crossing=() if crossing is None else tuple((float(t), float(r)) for t, r in crossing),
        )

    def cell_costs(self) -> np.ndarray:
        """Cost of entering each cell in brain ticks (one tick: a cell at cruise speed), flat,
        index ``y * width + x``; inf for keep-out cells. A cell of level L costs its measured
        crossing time on level ground, longer on a slope (the rover's speed is along the
        surface: x 1 / cos(slope)), plus its measured failure risk in ticks."""
        if not self.crossing:
            raise ValueError("this map was built without crossing terms: no cell costs")
        level = np.clip(self.hazard.astype(np.int64), 1, IMPASSABLE - 1) - 1
        time = np.array([t for t, _ in self.crossing])[level]
        risk = np.array([r for _, r in self.crossing])[level]
        cost = time / np.cos(self.cell_slope) + risk
        cost[self.keep_out] = np.inf
        return cost.ravel()

    def share_kept_out(self) -> dict[int, float]:
        """Share of the cells of each hazard level present that are keep-out."""
        return {
            int(lv): float(self.keep_out[self.hazard == lv].mean()) for lv in np.unique(self.hazard)
        }

    def keep_out_at(self, x: float, y: float) -> bool:
        """Is a footprint centred at world (x, y) [m] keep-out? True when any of the (up to 4)
        vertices around the point is, and when the footprint disc does not lie on the ground:
        off the map, or over its rim (:attr:`rim`; plain Python: the supervisor's checks of
        reverse and side-shift targets)."""
        return self._keep_out_xy(x, y)

    @property
    def rim(self) -> float:
        """[m] from the map's edge, the band no footprint centre may enter: the heightfield's
        outermost vertices sit half a spacing inside the map, so a footprint disc centred
        closer than that plus its radius hangs over the end of the ground (a rover shifted
        there to pass another one dropped off the map's edge and tipped in the stall check)."""
        return 0.5 * self.spacing + self.limits.footprint_radius

    @cached_property
    def _keep_out_xy(self):
        rows = self.vertex_keep_out.tolist()  # lists of bools: no numpy per call
        d = self.spacing
        ny, nx = self.vertex_keep_out.shape
        ex, ey = self.frame.extent
        rim = self.rim

        def keep_out_xy(x: float, y: float) -> bool:
            if not (rim <= x <= ex - rim and rim <= y <= ey - rim):  # also NaN
                return True
            # vertex i sits at (i + 0.5) d: the ones either side of the point
            u, v = x / d - 0.5, y / d - 0.5
            i0, j0 = math.floor(u), math.floor(v)
            i0, i1 = max(i0, 0), min(i0 + 1, nx - 1)
            j0, j1 = max(j0, 0), min(j0 + 1, ny - 1)
            r0, r1 = rows[j0], rows[j1]
            return r0[i0] or r0[i1] or r1[i0] or r1[i1]

        return keep_out_xy


__all__ = [
    "LATERAL_ROOM",
    "MARGIN",
    "RoverLimits",
    "Stability",
    "TipEdge",
    "TraversabilityMap",
    "analyse_heights",
    "patch_half_width",
    "squeeze_by_axis",
    "squeezed_cells",
    "stability",
    "stability_margins",
    "support_polygon",
    "tip_angles",
]
