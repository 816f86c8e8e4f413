"""Hazard maps: generation, canonical maps shipped in ``assets/terrain``, user maps.

A map is a :class:`TerrainMap`: hazard levels 1..5 (5 impassable) plus the continuous fields they
were classified from, so the physics body can turn the same terrain into heights.

Hazard model (documented choice, paper leaves it open): the fractal noise is a *ruggedness*
field; hazard is its class by quantile thresholds. Level 5 is the most rugged share of the site
(boulder fields, scarps) that a small rover cannot cross; levels 1-4 are increasingly rough but
drivable. A second, smoother noise field is the *elevation* (large-scale relief).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from marsbullet.core.assets import asset_path, assets_root
from marsbullet.core.errors import InputError
from marsbullet.core.paths import regular_input
from marsbullet.core.seeding import Streams
from marsbullet.terrain.noise import fractal_noise

IMPASSABLE = 5

# Quantile cut points of the ruggedness field between hazard levels 1|2|3|4|5. The last one
# makes ~14 % of cells impassable; with pockets cut off by them the reachable share lands at
# the paper's 83-85 %.
DEFAULT_CUTS = (0.40, 0.60, 0.75, 0.86)


@dataclass(frozen=True)
class TerrainMap:
    """A site map.

    Attributes:
        hazard: (H, W) uint8, levels 1..5; row index is grid y, column index is grid x.
        ruggedness: (H, W) float in [0, 1] the hazard was classified from.
        elevation: (H, W) float in [0, 1], large-scale relief (physics body scales it to metres).
        name: where the map came from.
    """

    hazard: np.ndarray
    ruggedness: np.ndarray
    elevation: np.ndarray
    name: str = "custom"
    meta: dict = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return self.hazard.shape  # (H, W)

    @property
    def passable(self) -> np.ndarray:
        return self.hazard < IMPASSABLE

    def start_cell(self) -> tuple[int, int]:
        """The map centre as (x, y): robots start here and the base station stands here."""
        h, w = self.shape
        return (w // 2, h // 2)


def _clear_landing_site(hazard: np.ndarray, radius: int = 2) -> None:
    """Make the centre (landing site, base station) passable so every run can start."""
    h, w = hazard.shape
    cy, cx = h // 2, w // 2
    hazard[max(0, cy - radius) : cy + radius + 1, max(0, cx - radius) : cx + radius + 1] = 1


def generate_rugged(
    streams: Streams, width: int = 100, height: int = 100, cuts: tuple[float, ...] = DEFAULT_CUTS
) -> TerrainMap:
    """A seeded rugged map (any W x H), drawn from the run's ``terrain`` stream."""
    rng = streams.rng("terrain")
    rugged = fractal_noise(rng, height, width, beta=2.4)
    elevation = fractal_noise(rng, height, width, beta=3.2)
    thresholds = np.quantile(rugged, cuts)
    hazard = (1 + np.searchsorted(thresholds, rugged, side="right")).astype(np.uint8)
    _clear_landing_site(hazard)
    return TerrainMap(
        hazard,
        rugged,
        elevation,
        name=f"rugged(seed={streams.seed})",
        meta={"seed": streams.seed, "cuts": list(cuts)},
    )


def generate_flat(width: int = 100, height: int = 100) -> TerrainMap:
    """The paper's baseline: no hazard anywhere."""
    zeros = np.zeros((height, width))
    return TerrainMap(np.ones((height, width), np.uint8), zeros, zeros.copy(), name="flat")


# --------------------------------------------------------------------------- loading

CANONICAL = ("rugged", "flat")


def canonical_path(name: str) -> Path:
    return asset_path("terrain", f"{name}.npz")


def save_npz(terrain: TerrainMap, path: Path) -> None:
    np.savez_compressed(
        path,
        hazard=terrain.hazard,
        ruggedness=terrain.ruggedness.astype(np.float32),
        elevation=terrain.elevation.astype(np.float32),
        meta=np.array(json.dumps(terrain.meta)),
    )


def _from_hazard(hazard: np.ndarray, name: str) -> TerrainMap:
    """A map given only hazard levels: ruggedness and elevation follow the levels."""
    rugged = (hazard.astype(np.float64) - 1.0) / 4.0
    return TerrainMap(hazard.astype(np.uint8), rugged, np.zeros_like(rugged), name=name)


#: Largest map side in cells: a map's memory (and a run's) grows with its area; 2000x2000
#: keeps a run's arrays well under 2 GB, and a bigger file is refused before it is read whole.
MAX_SIDE = 2000


def check_shape(shape: tuple[int, ...], field_name: str) -> None:
    """A map's shape (H, W): 2-D, 3..MAX_SIDE a side; InputError naming ``field_name``."""
    if len(shape) != 2 or min(shape) < 3:
        raise InputError(field_name, f"map must be a 2-D array of at least 3x3, got {shape}")
    if max(shape) > MAX_SIDE:
        h, w = shape
        raise InputError(
            field_name, f"map is {w}x{h} cells: at most {MAX_SIDE}x{MAX_SIDE} are supported"
        )


#: Largest array a map file may hold [bytes], read from its header before any data: a
#: MAX_SIDE x MAX_SIDE float64 field. A compressed "bomb" is refused before it is inflated.
MAX_ARRAY_BYTES = MAX_SIDE * MAX_SIDE * 8
#: Largest ``meta`` entry of a .npz map [bytes] (a small JSON object).
MAX_META_BYTES = 1 << 20
NPZ_KEYS = ("hazard", "ruggedness", "elevation", "meta")


def npy_header(fh, what: str, field_name: str) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from the header of the .npy stream ``fh`` (nothing else is read), with
    the public readers of the numpy in use; InputError naming ``field_name`` if it has none."""
    fmt = np.lib.format
    try:
        version = fmt.read_magic(fh)
        if version == (1, 0):
            shape, _, dtype = fmt.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, _, dtype = fmt.read_array_header_2_0(fh)
        else:
            raise ValueError(f"unsupported .npy version {version}")
    except Exception as exc:  # numpy raises ValueError and others for a malformed header
        raise InputError(field_name, f"{what} is not a NumPy array file: {exc}") from None
    if dtype.hasobject:
        raise InputError(field_name, f"{what} holds Python objects, not numbers")
    return tuple(int(n) for n in shape), dtype


def check_array_size(
    shape: tuple[int, ...], dtype: np.dtype, what: str, field_name: str, limit: int
) -> None:
    """InputError naming ``field_name`` if an array of ``shape`` and ``dtype`` is over ``limit``
    bytes (from a header, before the data is read)."""
    size = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if size > limit:
        raise InputError(
            field_name,
            f"{what} would be {size / 1024**2:.0f} MB in memory (at most {limit / 1024**2:.0f} MB)",
        )


def _check_file(path: Path, field_name: str) -> None:
    """Every array of a map file checked from its header, before any is read: shape (at most
    MAX_SIDE a side) and size in memory; the file's kind from its first bytes."""
    import zipfile

    suffix = path.suffix.lower()
    if suffix == ".npy":
        with open(path, "rb") as fh:
            shape, dtype = npy_header(fh, path.name, field_name)
        check_shape(shape, field_name)
        check_array_size(shape, dtype, path.name, field_name, MAX_ARRAY_BYTES)
        return
    if suffix == ".npz":
        try:
            zf = zipfile.ZipFile(path)
        except (zipfile.BadZipFile, OSError) as exc:
            raise InputError(field_name, f"{path.name} is not a .npz (zip) file: {exc}") from None
        with zf:
            names = {n.removesuffix(".npy") for n in zf.namelist()}
            if "hazard" not in names:
                raise InputError(field_name, f"{path.name} has no 'hazard' array")
            for key in NPZ_KEYS:
                if key not in names:
                    continue
                try:
                    with zf.open(f"{key}.npy") as fh:
                        shape, dtype = npy_header(fh, f"{path.name}:{key}", field_name)
                except (zipfile.BadZipFile, OSError, KeyError) as exc:
                    raise InputError(field_name, f"cannot read {path.name}: {exc}") from None
                if key == "meta":
                    check_array_size(shape, dtype, f"{path.name}:meta", field_name, MAX_META_BYTES)
                    continue
                if key == "hazard":
                    check_shape(shape, field_name)
                check_array_size(shape, dtype, f"{path.name}:{key}", field_name, MAX_ARRAY_BYTES)
        return
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:  # reads the header only
            check_shape((img.height, img.width), field_name)
    except (UnidentifiedImageError, OSError, Image.DecompressionBombError) as exc:
        raise InputError(field_name, f"cannot read {path.name} as an image: {exc}") from None


def _check_hazard(hazard: np.ndarray, field_name: str) -> np.ndarray:
    check_shape(hazard.shape, field_name)
    if not np.issubdtype(hazard.dtype, np.number) or not np.isfinite(hazard).all():
        raise InputError(field_name, "map values must be finite numbers")
    if hazard.min() < 1 or hazard.max() > 5 or not np.all(hazard == np.round(hazard)):
        raise InputError(field_name, "hazard levels must be integers 1..5")
    return hazard.astype(np.uint8)


def load_map(spec: str, field_name: str = "map") -> TerrainMap:
    """Load a map by canonical name (``rugged``, ``flat``) or by path (.npz, .npy, .png).

    * ``.npz``: keys ``hazard`` (required), ``ruggedness`` and ``elevation`` (optional).
    * ``.npy``: integer hazard levels 1..5, shape (H, W).
    * ``.png``: 8-bit greyscale; values 1..5 are hazard levels directly, otherwise 0-255 is
      quantised into five equal bands (255 = impassable).
    """
    if spec in CANONICAL:
        try:
            path = canonical_path(spec)
        except FileNotFoundError as exc:
            raise InputError(field_name, str(exc)) from None
        terrain = _load_npz(path, field_name)
        return TerrainMap(
            terrain.hazard, terrain.ruggedness, terrain.elevation, name=spec, meta=terrain.meta
        )
    path = Path(spec)
    if path.suffix.lower() not in {".npz", ".npy", ".png"}:
        names = ", ".join(CANONICAL)
        raise InputError(
            field_name, f"unknown map {spec!r}: use one of {names} or a .npz/.npy/.png file"
        )
    regular_input(path, field_name, "map file")  # a folder, FIFO or device says so
    _check_file(path, field_name)  # sizes from the headers: nothing big is read before this
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _load_npz(path, field_name)
    if suffix == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except Exception as exc:  # malformed file: numpy raises several types
            raise InputError(field_name, f"cannot read {spec}: {exc}") from None
        return _from_hazard(_check_hazard(np.asarray(arr), field_name), path.name)
    import cv2

    # At the image's own depth (8 or 16 bit), in grey: a 16-bit map keeps its levels.
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE | cv2.IMREAD_ANYDEPTH)
    if img is None:
        raise InputError(field_name, f"cannot read {spec} as an image")
    if img.dtype not in (np.uint8, np.uint16):
        raise InputError(field_name, f"{spec}: expected an 8- or 16-bit image, got {img.dtype}")
    if img.min() >= 1 and img.max() <= 5:
        hazard = img
    else:  # five equal bands of the depth's range (the top one impassable)
        levels = 1 << (8 * img.dtype.itemsize)
        hazard = 1 + np.minimum(img.astype(np.int64) * 5 // levels, 4)
    return _from_hazard(_check_hazard(hazard, field_name), path.name)


def _field01(data, key: str, name: str, field_name: str) -> np.ndarray | None:
    """Optional continuous field ``key`` of a .npz map: finite numbers in [0, 1] (the physics
    body scales them to heights; a NaN would leave a rover with no ground under it)."""
    if key not in data:
        return None
    arr = np.asarray(data[key])
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise InputError(field_name, f"{name}: {key} must hold real numbers")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        raise InputError(field_name, f"{name}: {key} holds NaN or infinite values")
    if arr.size and (arr.min() < 0.0 or arr.max() > 1.0):
        raise InputError(field_name, f"{name}: {key} must lie in [0, 1]")
    return arr


def _check_meta(meta: object, name: str, field_name: str) -> None:
    """A map's metadata: a JSON object; its ``seed`` (of the heightfield's bump texture), if
    any, a seed like any other."""
    from marsbullet.core.seeding import check_seed

    if not isinstance(meta, dict):
        raise InputError(field_name, f"{name}: meta must be a JSON object")
    if "seed" in meta:
        try:
            check_seed(meta["seed"])
        except InputError as exc:
            raise InputError(field_name, f"{name}: meta seed {exc.message}") from None


def _load_npz(path: Path, field_name: str) -> TerrainMap:
    try:
        with np.load(path, allow_pickle=False) as data:
            hazard = _check_hazard(np.asarray(data["hazard"]), field_name)
            rugged = _field01(data, "ruggedness", path.name, field_name)
            elev = _field01(data, "elevation", path.name, field_name)
            meta = json.loads(str(data["meta"])) if "meta" in data else {}
    except InputError:
        raise
    except Exception as exc:
        raise InputError(field_name, f"cannot read {path.name}: {exc}") from None
    _check_meta(meta, path.name, field_name)
    base = _from_hazard(hazard, path.stem)
    return TerrainMap(
        hazard,
        rugged if rugged is not None and rugged.shape == hazard.shape else base.ruggedness,
        elev if elev is not None and elev.shape == hazard.shape else base.elevation,
        name=path.stem,
        meta=meta,
    )


def map_file(spec: str | None) -> str | None:
    """The file a map spec names, or None for a canonical name, ``random`` or no map: a run's
    store key holds the content of a map file, not only its name (docs/sweeps.md)."""
    if spec is None or spec in (*CANONICAL, "random"):
        return None
    return spec


class MapCache:
    """Maps loaded once per spelling (a sweep checks many parameter sets on the same maps); a
    map that failed to load fails the same way again without another read."""

    def __init__(self) -> None:
        self._maps: dict[str, TerrainMap | InputError] = {}

    def load(self, spec: str, field_name: str = "map") -> TerrainMap:
        if spec not in self._maps:
            try:
                self._maps[spec] = load_map(spec, "map")
            except InputError as exc:
                self._maps[spec] = exc
        got = self._maps[spec]
        if isinstance(got, InputError):
            raise InputError(field_name, got.message)
        return got


def load_cached(spec: str, maps: MapCache | None, field_name: str = "map") -> TerrainMap:
    """``load_map`` through ``maps`` when given."""
    return load_map(spec, field_name) if maps is None else maps.load(spec, field_name)


__all__ = [
    "CANONICAL",
    "IMPASSABLE",
    "MAX_SIDE",
    "MapCache",
    "TerrainMap",
    "assets_root",
    "generate_flat",
    "generate_rugged",
    "load_map",
    "save_npz",
]
