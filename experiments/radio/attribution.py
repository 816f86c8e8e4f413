"""F4 on both bodies at full scale, side by side, from two committed references.

    python experiments/radio/attribution.py [--docs docs/studies/radio.md]

F4's effect per robot count, relative to the base-station runs' own mean: (base - rendezvous)
/ base of the mean unique data at risk, from configuration means (> 0: the paper's direction):

* grid body, 20 seeds, radios ``paper`` / ``ray`` / ``uhf``, the paper's meetings:
  ``experiments/radio/reference_grid/means.csv`` (``reproduce radio --body grid``);
* physics body, 5 seeds, range-only radios / PyBullet's ray on both links / the ray on the
  data link only: ``experiments/validation/reference/terrain_comm.csv`` (the validation study's
  terrain rows, 3 and 5 rovers; made before the rover redesign).

Ratios of means, not the studies' paired per-seed verdicts (the validation reference's runs
table has no per-seed unique data): a side-by-side of the two bodies under the same kinds of
radio. ``--docs`` writes the table into the page's generated block.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
GRID = ROOT / "experiments" / "radio" / "reference_grid" / "means.csv"
PHYSICS = ROOT / "experiments" / "validation" / "reference" / "terrain_comm.csv"
DOCS_WHO = "python experiments/radio/attribution.py --docs"
ROBOTS = (3, 5)  # the robot counts both references ran
GRID_RADIOS = ("paper", "ray", "uhf")
PHYSICS_RADIOS = {
    "range only": "range only",
    "line of sight": "ray, both links",
    "line of sight, data link only": "ray, data link only",
}


def _read(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _relative(base: float, rendezvous: float) -> float:
    return (base - rendezvous) / base


def table() -> str:
    grid = {
        (r["radio"], r["strategy"], int(r["robots"])): float(r["mean_unique"])
        for r in _read(GRID)
        if r["meeting"] in ("", "paper")
    }
    physics = {
        (r["radios"], r["strategy"], int(r["robots"])): float(r["mean_unique"])
        for r in _read(PHYSICS)
    }
    cols = [f"grid, {r} (20 seeds)" for r in GRID_RADIOS]
    cols += [f"physics, {label} (5 seeds)" for label in PHYSICS_RADIOS.values()]
    lines = [
        "**Exploratory, not a planned comparison**: the radio study's own physics arms were "
        "replaced by the validation reference's terrain rows after the data; ratios of "
        "configuration means, no test, no verdict.",
        "",
        "| robots | " + " | ".join(cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    for n in ROBOTS:
        cells = [_relative(grid[(r, "base", n)], grid[(r, "rendezvous", n)]) for r in GRID_RADIOS]
        # the base runs' radio: a base run asks over no long link, so "data link only" is the
        # line-of-sight base run itself (the validation study runs it once)
        for radios in PHYSICS_RADIOS:
            base = physics[("range only" if radios == "range only" else "line of sight", "base", n)]
            cells.append(_relative(base, physics[(radios, "rendezvous", n)]))
        lines.append(f"| {n} | " + " | ".join(f"{v:+.2f}" for v in cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--docs", default=None, help="rewrite this page's generated block")
    args = p.parse_args(argv)
    text = table()
    sys.stdout.write(text + "\n")
    if args.docs:
        from marsbullet.core.docblocks import write_block

        write_block(args.docs, DOCS_WHO, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
