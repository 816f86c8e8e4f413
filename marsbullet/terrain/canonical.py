"""Regenerate the canonical maps shipped in ``assets/terrain`` (and their previews).

    python -m marsbullet.terrain.canonical [--out assets/terrain]

The rugged map is ``generate_rugged(Streams(CANONICAL_RUGGED_SEED))``, 100 x 100; seed 8 was
picked among seeds 0-29 because its accessible share (reachable from the centre) is 84.5 %,
inside the paper's 83-85 %. A test checks the shipped files still equal the generator's output.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from marsbullet.core.seeding import Streams
from marsbullet.terrain.maps import TerrainMap, generate_flat, generate_rugged, save_npz

CANONICAL_RUGGED_SEED = 8

# Hazard colours for previews: green (easy) -> red (impassable), BGR for OpenCV.
HAZARD_BGR = np.array(
    [[0, 0, 0], [120, 200, 120], [90, 220, 220], [60, 170, 240], [40, 110, 230], [40, 30, 160]],
    dtype=np.uint8,
)


def canonical_maps() -> dict[str, TerrainMap]:
    rugged = generate_rugged(Streams(CANONICAL_RUGGED_SEED))
    return {
        "rugged": TerrainMap(
            rugged.hazard, rugged.ruggedness, rugged.elevation, "rugged", rugged.meta
        ),
        "flat": generate_flat(),
    }


def preview(terrain: TerrainMap, scale: int = 3) -> np.ndarray:
    """BGR image of the hazard map, y up (row 0 drawn at the bottom), ``scale`` px per cell."""
    img = HAZARD_BGR[terrain.hazard][::-1]
    return np.kron(img, np.ones((scale, scale, 1), dtype=np.uint8))


def main(argv: list[str] | None = None) -> None:
    import cv2

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("assets/terrain"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, terrain in canonical_maps().items():
        save_npz(terrain, args.out / f"{name}.npz")
        cv2.imwrite(str(args.out / f"{name}_preview.png"), preview(terrain))


if __name__ == "__main__":
    main()
