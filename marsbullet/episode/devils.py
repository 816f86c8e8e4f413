"""Scoring several devils, static or passing, against the ground truth (hooks and records only:
the brain never sees the devils).

:func:`match_sources` pairs found sources with true devils by the Hungarian assignment
(``scipy.optimize.linear_sum_assignment``) on their distance, pairs farther apart than a gate
not allowed; what is left over are misses (true devils) and false detections (found ones).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment


class Matching(NamedTuple):
    pairs: list[tuple[int, int, float]]  # (found index, true index, distance [m])
    misses: list[int]  # true devils no found source was matched to
    false: list[int]  # found sources matched to no true devil


def match_sources(found: np.ndarray, true: np.ndarray, gate: float) -> Matching:
    """Hungarian assignment of ``found`` (F, 2) to ``true`` (T, 2) positions [m] minimising the
    summed distance; a pair farther apart than ``gate`` m is not a match."""
    found = np.asarray(found, float).reshape(-1, 2)
    true = np.asarray(true, float).reshape(-1, 2)
    if len(found) == 0 or len(true) == 0:
        return Matching([], list(range(len(true))), list(range(len(found))))
    d = np.hypot(found[:, None, 0] - true[None, :, 0], found[:, None, 1] - true[None, :, 1])
    big = 1e9
    rows, cols = linear_sum_assignment(np.where(d <= gate, d, big))
    pairs = [(int(i), int(j), float(d[i, j])) for i, j in zip(rows, cols, strict=True)]
    pairs = [p for p in pairs if p[2] <= gate]
    got_f = {p[0] for p in pairs}
    got_t = {p[1] for p in pairs}
    return Matching(
        pairs,
        [j for j in range(len(true)) if j not in got_t],
        [i for i in range(len(found)) if i not in got_f],
    )


def angle_gap_deg(a: float, b: float) -> float:
    """|a - b| in degrees, wrapped to [0, 180]."""
    return abs((a - b + 180.0) % 360.0 - 180.0)


def relative(a: float | None, b: float) -> float | None:
    return None if a is None or b == 0 or not math.isfinite(a) else abs(a - b) / abs(b)


def static_matching(
    sources: Sequence[dict], devils: Sequence, t: float, gate: float
) -> dict[str, object]:
    """Record entry for the static multi-source fit at time ``t``: every source, its matched
    devil and distance, misses and false detections."""
    true = np.array([d.position(t) for d in devils]).reshape(-1, 2)
    found = np.array([[s["x"], s["y"]] for s in sources]).reshape(-1, 2)
    m = match_sources(found, true, gate)
    return {
        "found": len(found),
        "true": len(true),
        "pairs": [
            {
                "found": i,
                "devil": j,
                "distance": dist,
                "relative_strength_error": relative(sources[i]["strength"], devils[j].strength),
            }
            for i, j, dist in m.pairs
        ],
        "misses": m.misses,
        "false_detections": m.false,
    }
