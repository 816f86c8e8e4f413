"""Heights in metres from a hazard map, and the one cell <-> world conversion.

The physics body drives on the same terrain the grid body plans on: the map's smooth
``elevation`` noise becomes the large-scale relief, and each cell's hazard level becomes a
physical surface the rover either can or cannot cross (documented choice, the paper leaves it
open; wheel radius 0.10 m, the shipped rover's):

===== ============================================ ==========================================
level surface                                      measured (docs/physics.md)
===== ============================================ ==========================================
1     smooth relief only                           easy ground
2     bumps, 2 cm standard deviation               gravel
3     bumps, 4 cm s.d. (peaks ~12 cm)              rough: more heading corrections
4     bumps, 6 cm s.d. (peaks ~18 cm, above the    very rough: the rover can high-centre on
      0.10 m chassis clearance)                    a rock and get stuck (3 of 16 trial
                                                   crossings of a 12 m band strand)
5     boulder block 0.8 m (+ up to 0.2 m) high,    taller than the chassis and 8x the wheel
      walls >= 50 deg at 0.5 m vertex spacing      radius: a step no wheel climbs, steeper
                                                   than the 45 deg tip-over slope and higher
                                                   than the 0.5 m antenna (blocks radio too)
===== ============================================ ==========================================

The bump texture is seeded noise from the map's own seed (``meta["seed"]``), so one map always
gives one heightfield. Relief defaults to 1.5 x the cell size, which keeps the steepest
elevation slope of the shipped noise (0.12 per cell) near 10 deg at any cell size, inside the
20 deg nominal slope limit.

Frames (docs/physics.md). World x runs along grid x (array column), world y
along grid y (array row); the map's lower-left corner is the world origin, so cell (x, y)
covers ``[x*s, (x+1)*s) x [y*s, (y+1)*s)`` and its centre is ``((x+0.5)*s, (y+0.5)*s)``.
Height vertices sit at sub-cell centres ``((i+0.5)*d, (j+0.5)*d)`` with ``d = s/k``, so every
vertex lies inside exactly one cell and obstacle walls straddle cell borders symmetrically.
PyBullet puts ``numHeightfieldRows`` along x and reads the flat array as ``i + j*numRows``
(= C order of a ``[j, i]`` = ``[y, x]`` array), and recentres the shape on (min+max)/2 in z;
:meth:`Heightfield.body_position` undoes both.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams
from marsbullet.terrain.maps import IMPASSABLE, TerrainMap
from marsbullet.terrain.noise import fractal_noise

# Bump height standard deviation [m] per hazard level 1..4 (index 0 unused).
ROUGHNESS = (0.0, 0.0, 0.02, 0.04, 0.06)
TEXTURE_BETA = 1.5  # spectral slope of the bump texture: rocks a few vertices across
BLOCK_HEIGHT = 0.8  # [m] level-5 boulder block above the local relief
BLOCK_JITTER = 0.2  # [m] extra, seeded, height variation on top of a block
VERTEX_SPACING = 0.5  # [m] target spacing of height samples (0.2 m halves the step rate)
RELIEF_PER_CELL = 1.5  # [m of relief per m of cell size] -> steepest noise slope ~10 deg
# ... on a 100-cell map. The elevation noise is normalised to [0, 1] over the whole map, so its
# steepest slope per cell grows as the map shrinks; relief scales with the map's side so a
# small test map is not steeper than the site it stands for.
RELIEF_REFERENCE_CELLS = 100
EXPLORATION_CELL = 2.0  # [m] physics cell of the exploration map (see docs/physics.md)
ANOMALY_CELL = 1.0  # [m] the paper's anomaly arena


@dataclass(frozen=True)
class HeightfieldConfig:
    """How a hazard map becomes metres. ``relief=None``: ``RELIEF_PER_CELL * cell_size``, scaled
    down on maps smaller than ``RELIEF_REFERENCE_CELLS`` a side (see :meth:`relief_for`)."""

    cell_size: float = ANOMALY_CELL  # [m]
    vertex_spacing: float = VERTEX_SPACING  # [m], rounded so a cell holds a whole number
    relief: float | None = None  # [m] height range of the elevation field
    block_height: float = BLOCK_HEIGHT  # [m]
    block_jitter: float = BLOCK_JITTER  # [m]
    roughness: tuple[float, ...] = ROUGHNESS  # [m] per level, index 0 unused

    def __post_init__(self) -> None:
        if not (np.isfinite(self.cell_size) and self.cell_size > 0):
            raise InputError(
                "cell_size", f"must be a positive number of metres, got {self.cell_size}"
            )
        if np.isfinite(self.vertex_spacing) and 0 < self.cell_size < self.vertex_spacing:
            raise InputError(
                "cell_size",
                f"must be at least {self.vertex_spacing:g} m (the heightfield's vertex "
                f"spacing), got {self.cell_size:g}",
            )
        if not (np.isfinite(self.vertex_spacing) and 0 < self.vertex_spacing <= self.cell_size):
            raise InputError(
                "vertex_spacing", f"must be in (0, cell_size], got {self.vertex_spacing}"
            )
        if self.block_height <= 0 or self.block_jitter < 0:
            raise InputError("block_height", "level-5 blocks need a positive height")
        if len(self.roughness) != 5 or min(self.roughness) < 0:
            raise InputError("roughness", "give 5 non-negative amplitudes (index 0 unused)")
        # A level-5 wall must be steeper than the 45 deg tip-over slope or the
        # rover could drive up it and the hazard level would mean nothing.
        wall = np.degrees(np.arctan(self.block_height / self.spacing))
        if wall < 45.0:
            raise InputError(
                "vertex_spacing", f"level-5 walls would be {wall:.0f} deg (< 45): use finer spacing"
            )

    @property
    def subcells(self) -> int:
        """Height samples per cell along each axis."""
        return max(1, round(self.cell_size / self.vertex_spacing))

    @property
    def spacing(self) -> float:
        """Actual vertex spacing [m]."""
        return self.cell_size / self.subcells

    def relief_for(self, shape: tuple[int, int]) -> float:
        """Relief [m] of the elevation field on a map of ``shape`` (H, W) cells."""
        if self.relief is not None:
            return float(self.relief)
        side = max(shape) / RELIEF_REFERENCE_CELLS
        return RELIEF_PER_CELL * self.cell_size * min(1.0, side)

    @classmethod
    def exploration(cls) -> HeightfieldConfig:
        return cls(cell_size=EXPLORATION_CELL)


@dataclass(frozen=True)
class GridFrame:
    """The one cell <-> world conversion (z comes from :class:`Heightfield`)."""

    width: int  # cells along x
    height: int  # cells along y
    cell_size: float  # [m]

    @property
    def extent(self) -> tuple[float, float]:
        return (self.width * self.cell_size, self.height * self.cell_size)

    def cell_to_world(self, cells: np.ndarray | tuple) -> np.ndarray:
        """Cell (x, y) index pairs (..., 2) -> world (X, Y) of the cell centres in metres."""
        return (np.asarray(cells, dtype=np.float64) + 0.5) * self.cell_size

    def world_to_cell(self, xy: np.ndarray | tuple) -> np.ndarray:
        """World (X, Y) (..., 2) -> integer cell (x, y); points off the map give off-map cells."""
        return np.floor(np.asarray(xy, dtype=np.float64) / self.cell_size).astype(np.int64)

    def contains(self, cells: np.ndarray | tuple) -> np.ndarray:
        c = np.asarray(cells)
        return (
            (c[..., 0] >= 0)
            & (c[..., 0] < self.width)
            & (c[..., 1] >= 0)
            & (c[..., 1] < self.height)
        )


#: Most height samples of one heightfield (2048 x 2048): its arrays, PyBullet's copy and the
#: noise that textures it stay well under 2 GB; more fails before anything is allocated.
MAX_VERTICES = 2048 * 2048


def check_size(shape: tuple[int, int], config: HeightfieldConfig) -> None:
    """A map of ``shape`` (H, W) cells at ``config`` fits in MAX_VERTICES height samples;
    InputError naming ``cell_size`` otherwise."""
    h, w = shape
    k = config.subcells
    n = (h * k) * (w * k)
    if n > MAX_VERTICES:
        raise InputError(
            "cell_size",
            f"{config.cell_size:g} m cells on a {w}x{h} map need {n:,} height samples "
            f"(at most {MAX_VERTICES:,}: use smaller cells or a smaller map)",
        )


@dataclass(frozen=True)
class Heightfield:
    """Heights [m] at sub-cell vertices: ``heights[j, i]`` at world ((i+.5)d, (j+.5)d).

    Attributes:
        heights: (H*k, W*k) float64 metres, row = y index, column = x index.
        frame: the cell <-> world conversion.
        spacing: vertex spacing d [m].
    """

    heights: np.ndarray
    frame: GridFrame
    spacing: float

    @cached_property
    def rows(self) -> int:
        """PyBullet ``numHeightfieldRows``: vertex count along x."""
        return self.heights.shape[1]

    @cached_property
    def columns(self) -> int:
        """PyBullet ``numHeightfieldColumns``: vertex count along y."""
        return self.heights.shape[0]

    def pybullet_data(self) -> np.ndarray:
        """The flat heights PyBullet reads as ``i + j*numRows``.

        A float64 array, not a list: PyBullet reads either as the same doubles (then floats),
        and the list's 160k Python floats cost ~5 MB at the run's peak (docs/physics.md)."""
        return self.heights.ravel(order="C")

    def body_position(self) -> tuple[float, float, float]:
        """Where to put the heightfield body so vertex (i, j) lands at its world position."""
        x0 = 0.5 * self.spacing + 0.5 * (self.rows - 1) * self.spacing
        y0 = 0.5 * self.spacing + 0.5 * (self.columns - 1) * self.spacing
        return (x0, y0, 0.5 * (float(self.heights.min()) + float(self.heights.max())))

    @cached_property
    def _rows_list(self) -> list[list[float]]:
        return self.heights.tolist()

    @cached_property
    def height_xy(self):
        """:meth:`height_at` for one point ``height_xy(x, y)``, in plain Python (hot path: no
        numpy call; a closure over the grid's constants, built once)."""
        d, rows, cols = self.spacing, self.rows, self.columns
        u_max, v_max, i_max, j_max = rows - 1.0, cols - 1.0, rows - 2, cols - 2
        h = self._rows_list
        if i_max < 0 or j_max < 0:  # a single row or column of vertices

            def height_xy(x: float, y: float) -> float:
                u = min(max(x / d - 0.5, 0.0), u_max)
                v = min(max(y / d - 0.5, 0.0), v_max)
                i, j = min(int(u), i_max), min(int(v), j_max)
                if i < 0 or j < 0:
                    return float(self.heights[max(j, 0), max(i, 0)])
                return _bilinear(h, i, j, u - i, v - j)

            return height_xy

        def height_xy(x: float, y: float) -> float:
            u = x / d - 0.5
            u = 0.0 if u < 0.0 else (u_max if u > u_max else u)
            v = y / d - 0.5
            v = 0.0 if v < 0.0 else (v_max if v > v_max else v)
            i = int(u)
            j = int(v)
            if i > i_max:
                i = i_max
            if j > j_max:
                j = j_max
            fu, fv = u - i, v - j
            r0, r1 = h[j], h[j + 1]
            a = r0[i]
            lo = a + fu * (r0[i + 1] - a)
            b = r1[i]
            hi = b + fu * (r1[i + 1] - b)
            return lo + fv * (hi - lo)

        return height_xy

    @cached_property
    def cell_centre_heights(self) -> np.ndarray:
        """(H, W) terrain height [m] at every cell centre."""
        w, h = self.frame.width, self.frame.height
        xx, yy = np.meshgrid(np.arange(w), np.arange(h))
        return self.height_at(self.frame.cell_to_world(np.stack([xx, yy], axis=-1)))

    def height_at(self, xy: np.ndarray | tuple) -> np.ndarray:
        """Bilinear terrain height [m] under world points (..., 2); clamped at the edges."""
        p = np.asarray(xy, dtype=np.float64) / self.spacing - 0.5
        coords = np.stack([p[..., 1].ravel(), p[..., 0].ravel()])
        z = interp_linear(self.heights, coords[0], coords[1])
        return z.reshape(p.shape[:-1])


def interp_linear(data: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """``scipy.ndimage.map_coordinates(data, [rows, cols], order=1, mode="nearest")``, bit for bit.

    Numpy only: scipy.ndimage costs a physics process ~26 MB of RSS in imports (docs/physics.md).
    Scipy's arithmetic: per axis the weights ``w0 = 1 - frac`` and ``w1 = 1 - w0`` of the
    unclamped coordinate, the two sample indices clamped to the grid ("nearest"), and the four
    terms ``(value * w_row) * w_col`` summed in scipy's order from 0.0 — so an edge value comes
    out as ``v * w0 + v * w1``, not exactly ``v``, as in scipy (tests/terrain/test_interp.py
    compares them bit for bit on random grids, inside and outside)."""
    rows, cols = np.asarray(rows, dtype=np.float64), np.asarray(cols, dtype=np.float64)

    def axis(cc: np.ndarray, n: int):
        floor = np.floor(cc)
        lo = floor.astype(np.intp)
        w0 = 1.0 - (cc - floor)
        return lo.clip(0, n - 1), (lo + 1).clip(0, n - 1), w0, 1.0 - w0

    r0, r1, wr0, wr1 = axis(rows, data.shape[0])
    c0, c1, wc0, wc1 = axis(cols, data.shape[1])
    t = 0.0 + data[r0, c0] * wr0 * wc0
    t = t + data[r0, c1] * wr0 * wc1
    t = t + data[r1, c0] * wr1 * wc0
    return t + data[r1, c1] * wr1 * wc1


def _bilinear(h, i: int, j: int, fu: float, fv: float) -> float:
    lo = h[j][i] + fu * (h[j][i + 1] - h[j][i])
    hi = h[j + 1][i] + fu * (h[j + 1][i + 1] - h[j + 1][i])
    return lo + fv * (hi - lo)


def build_heightfield(terrain: TerrainMap, config: HeightfieldConfig | None = None) -> Heightfield:
    """Heights in metres for ``terrain`` (deterministic for a given map and config)."""
    cfg = config or HeightfieldConfig()
    check_size(terrain.shape, cfg)
    h_cells, w_cells = terrain.shape
    k, d = cfg.subcells, cfg.spacing
    # Vertex centres in cell-index units, for sampling cell-centred fields.
    u = (np.arange(w_cells * k) + 0.5) / k - 0.5
    v = (np.arange(h_cells * k) + 0.5) / k - 0.5
    vv, uu = np.meshgrid(v, u, indexing="ij")
    elevation = interp_linear(np.asarray(terrain.elevation, np.float64), vv, uu)
    # Each vertex lies strictly inside cell (i // k, j // k).
    hazard = np.repeat(np.repeat(terrain.hazard, k, axis=0), k, axis=1)
    seed = int(terrain.meta.get("seed", 0)) if isinstance(terrain.meta, dict) else 0
    texture = fractal_noise(Streams(seed).rng("heightfield"), *hazard.shape, beta=TEXTURE_BETA)
    texture = np.clip((texture - texture.mean()) / max(texture.std(), 1e-12), -3.0, 3.0)
    amplitude = np.asarray(cfg.roughness, np.float64)[np.minimum(hazard, IMPASSABLE - 1)]
    heights = cfg.relief_for(terrain.shape) * elevation + amplitude * texture
    block = hazard >= IMPASSABLE
    heights[block] += cfg.block_height + cfg.block_jitter * np.abs(texture[block]) / 3.0
    return Heightfield(heights, GridFrame(w_cells, h_cells, cfg.cell_size), d)


__all__ = [
    "ANOMALY_CELL",
    "EXPLORATION_CELL",
    "GridFrame",
    "Heightfield",
    "HeightfieldConfig",
    "build_heightfield",
]
