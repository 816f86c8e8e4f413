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


def closest_approach(devil, point: Sequence[float]) -> float:
    """Time [s] the devil's axis passes closest to ``point`` (its t_start if static), within
    its lifetime."""
    v2 = devil.vx**2 + devil.vy**2
    if v2 == 0:
        return devil.t_start
    t = devil.t_start + ((point[0] - devil.x) * devil.vx + (point[1] - devil.y) * devil.vy) / v2
    end = devil.t_start + devil.lifetime
    return float(min(max(t, devil.t_start), end if math.isfinite(end) else t))


def score_passes(
    tracks: Sequence,
    devils: Sequence,
    centre: Sequence[float],
    window: tuple[float, float],
    gate: float,
) -> dict[str, object]:
    """Every devil against the fitted ``tracks`` (:class:`~marsbullet.brain.anomaly.passes.
    Source`): each devil is taken at its closest approach to the array's ``centre`` (time
    t_ca, distance ``miss``); a track's error for that devil is the distance between the two
    positions at t_ca; tracks and devils are paired by the Hungarian assignment on it within
    ``gate`` m. Devils whose closest approach falls outside ``window`` (the run's time) are
    scored too but flagged ``in_window`` false. Errors: track [m], speed (relative), heading
    [deg], strength (relative, the model's units) and, for the image-charge model, the charge
    (Q ~ E0 H^2, relative)."""
    t_ca = [closest_approach(d, centre) for d in devils]
    p_true = np.array([d.position(t) for d, t in zip(devils, t_ca, strict=True)]).reshape(-1, 2)
    cost = np.full((len(tracks), len(devils)), np.inf)
    for i, s in enumerate(tracks):
        for j, t in enumerate(t_ca):
            cost[i, j] = float(np.hypot(*(s.position(t) - p_true[j])))
    pairs: list[tuple[int, int, float]] = []
    if len(tracks) and len(devils):
        big = 1e9
        rows, cols = linear_sum_assignment(np.where(cost <= gate, cost, big))
        pairs = [(int(i), int(j), float(cost[i, j])) for i, j in zip(rows, cols, strict=True)]
        pairs = [q for q in pairs if q[2] <= gate]
    by_devil = {j: (i, d) for i, j, d in pairs}
    rows_out = []
    for j, d in enumerate(devils):
        miss = float(np.hypot(*(p_true[j] - np.asarray(centre, float))))
        row: dict[str, object] = {
            "devil": j,
            "t_ca": t_ca[j],
            "miss": miss,
            "speed": math.hypot(d.vx, d.vy),
            "in_window": bool(window[0] <= t_ca[j] <= window[1]),
            "found": j in by_devil,
        }
        if j in by_devil:
            i, err = by_devil[j]
            s = tracks[i]
            true_speed = math.hypot(d.vx, d.vy)
            row.update(
                {
                    "track": i,
                    "track_error": err,
                    "speed_error": relative(s.speed, true_speed) if true_speed > 0 else None,
                    "heading_error_deg": angle_gap_deg(
                        s.heading_deg, math.degrees(math.atan2(d.vy, d.vx))
                    )
                    if true_speed > 0
                    else None,
                    "strength_error": relative(s.strength, d.strength),
                    "charge_error": None
                    if s.height is None
                    else relative(s.strength * s.height**2, d.strength * d.height**2),
                }
            )
        rows_out.append(row)
    matched = {i for i, _, _ in pairs}
    return {
        "devils": rows_out,
        "found": len(tracks),
        "false_detections": [i for i in range(len(tracks)) if i not in matched],
    }
