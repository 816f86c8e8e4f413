"""What a hazard level costs a rover, from the measured traversability trials (no PyBullet).

docs/physics.md measures each level 1-4 by crossing a 12 m band (``trials.hazard_trials``):
success rate and mean speed. The planner's cost of entering one cell of level L is the expected
time to cross it, in ticks (one tick: a cell at cruise speed):

    cost(L) = v(1) / v(L) + (1 - p) / p * FAILURE_TICKS,   p = success(L) ** (1 / cells per band)

``p`` is the per-cell success (the band is 6 cells of 2 m); a failure costs the stuck watchdog's
time plus a re-plan (``FAILURE_TICKS``). Level 5 never crosses: it is impassable on both bodies.
"""

from __future__ import annotations

from marsbullet.bodies.physics.control import MAX_SPEED, STUCK_TIME

# level -> (success over the band, mean speed [m/s]): the table in docs/physics.md
MEASURED = {1: (1.0, 0.201), 2: (1.0, 0.201), 3: (1.0, 0.200), 4: (0.875, 0.196)}
BAND_CELLS = 6  # 12 m band of 2 m cells
CELL_SIZE = 2.0  # [m] the cell size the trials used
# a failed crossing: the watchdog's stuck time, in ticks, plus one tick to back off and re-plan
FAILURE_TICKS = STUCK_TIME / (CELL_SIZE / MAX_SPEED) + 1.0


def hazard_costs() -> tuple[float, float, float, float]:
    """A* cost per hazard level 1-4 for the physics body (rounded to 0.01)."""
    v1 = MEASURED[1][1]
    out = []
    for level in (1, 2, 3, 4):
        success, speed = MEASURED[level]
        p = success ** (1.0 / BAND_CELLS)
        out.append(round(v1 / speed + (1.0 - p) / p * FAILURE_TICKS, 2))
    return tuple(out)  # type: ignore[return-value]
