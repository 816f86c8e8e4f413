"""Tables and figures of the passing-devils study (``marsbullet reproduce devils``).

Works on the study's rows (one per run and true devil: found, track / speed / heading /
strength / charge errors, miss distance) and on campaign run records (devils, posts, passes).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import itertools

import matplotlib.pyplot as plt
import numpy as np

from marsbullet.report.anomaly import write_csv

__all__ = [
    "docs_text",
    "figure_campaign_tracks",
    "figure_detected_vs_distance",
    "figure_error_vs_speed",
    "markdown_targets",
    "target_rows",
    "write_csv",
]

FOUND_WITHIN = 5.0  # m: "found" in the two-devil targets


def _median(values: Sequence[float | None], lost_is_inf: bool = True) -> float | None:
    """Median over runs; a devil not found counts as an infinite error (``lost_is_inf``)."""
    v = (
        [math.inf if x is None else float(x) for x in values]
        if lost_is_inf
        else [float(x) for x in values if x is not None]
    )
    return float(np.median(v)) if v else None


def _select(rows, **what) -> list[dict]:
    return [r for r in rows if all(r.get(k) == v for k, v in what.items())]


def _fmt(v: float | None, unit: str = "", scale: float = 1.0, nd: int = 2) -> str:
    if v is None:
        return "n/a"
    if not math.isfinite(v):
        return "lost"
    x = v * scale
    return (
        f"{x:.{nd}g} {unit}".strip()
        if abs(x) < 1e-2 or abs(x) >= 1e3
        else f"{x:.{nd}f} {unit}".strip()
    )


def _target(name, arm, value, target, ok, text) -> dict[str, Any]:
    return {
        "figure": name,
        "arm": arm,
        "measured": None if value is None or not math.isfinite(value) else round(value, 6),
        "shown": text,
        "target": target,
        "met": "yes" if ok else "no",
    }


def target_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Each figure of the study's target table, per arm, against its target."""
    out: list[dict[str, Any]] = []
    arms = sorted({r["arm"] for r in rows if r["part"] == "single"}, key=_arm_order)
    for speed, limit in ((5.0, 5.0), (20.0, 10.0)):
        for arm in arms:
            sel = _select(rows, part="single", arm=arm, speed=speed)
            if not sel:
                continue
            m = _median([r["track_error"] for r in sel])
            found = sum(bool(r["found"]) for r in sel)
            out.append(
                _target(
                    f"single devil at {speed:g} m/s: median track error at closest approach",
                    arm,
                    m,
                    f"<= {limit:g} m",
                    m is not None and m <= limit,
                    f"{_fmt(m, 'm')} ({found}/{len(sel)} found)",
                )
            )
    for speed in (5.0, 20.0):
        for arm in arms:
            sel = _select(rows, part="single", arm=arm, speed=speed)
            if not sel or arm == "gradient chase":
                continue
            sp = _median([r.get("speed_error") for r in sel])
            hd = _median([r.get("heading_error_deg") for r in sel])
            out.append(
                _target(
                    f"single devil at {speed:g} m/s: median speed error / heading error",
                    arm,
                    sp,
                    "<= 10 % / <= 5 deg",
                    sp is not None and hd is not None and sp <= 0.10 and hd <= 5.0,
                    f"{_fmt(sp, '%', 100)} / {_fmt(hd, 'deg')}",
                )
            )
    for arm in arms:
        sel = _select(rows, part="single", arm=arm, speed=5.0)
        if not sel or arm == "gradient chase":
            continue
        q = _median([r.get("charge_error") for r in sel])
        e0 = _median([r.get("strength_error") for r in sel])
        out.append(
            _target(
                "single devil at 5 m/s: median charge error (E0 error)",
                arm,
                q,
                "<= 25 %",
                q is not None and q <= 0.25,
                f"{_fmt(q, '%', 100)} ({_fmt(e0, '%', 100)})",
            )
        )
    for part, label in (("pair", "2 devils passing at 5 m/s"), ("static_pair", "2 static devils")):
        runs: dict[int, list[dict]] = {}
        for r in _select(rows, part=part):
            runs.setdefault(r["seed"], []).append(r)
        if not runs:
            continue
        both = [
            all(
                d["found"] and d["track_error"] is not None and d["track_error"] <= FOUND_WITHIN
                for d in devs
            )
            for devs in runs.values()
        ]
        found = sum(devs[0]["tracks_found"] for devs in runs.values())
        false = sum(devs[0]["false_detections"] for devs in runs.values())
        frac = float(np.mean(both))
        false_rate = false / found if found else 0.0
        arm = next(iter(runs.values()))[0]["arm"]
        out.append(
            _target(
                f"{label}: runs with both found within {FOUND_WITHIN:g} m; false detections",
                arm,
                frac,
                ">= 80 %; <= 10 %",
                frac >= 0.8 and false_rate <= 0.10,
                f"{_fmt(frac, '%', 100, 0)}; {false}/{found} ({_fmt(false_rate, '%', 100, 0)})",
            )
        )
    one = {arm: _select(rows, part="static_one", arm=arm) for arm in ("multi", "nls")}
    if one["multi"] and one["nls"]:
        m, n = (_median([r["track_error"] for r in one[a]]) for a in ("multi", "nls"))
        out.append(
            _target(
                "one static devil: median final distance error, multi vs nls",
                "multi",
                m,
                "no worse than nls",
                m is not None and n is not None and m <= n * 1.05,
                f"{_fmt(m, 'm', nd=3)} vs {_fmt(n, 'm', nd=3)}",
            )
        )
    return out


def _arm_order(arm: str) -> tuple[int, str]:
    order = {"line": 0, "triangle": 1, "grid": 2, "gradient chase": 3}
    return (order.get(arm, 9), arm)


def markdown_targets(targets: Sequence[Mapping[str, Any]]) -> str:
    lines = ["| figure | arm | measured | target | met |", "|---|---|---|---|---|"]
    for t in targets:
        lines.append(f"| {t['figure']} | {t['arm']} | {t['shown']} | {t['target']} | {t['met']} |")
    return "\n".join(lines)


#: Miss-distance bins of the campaign's detected fraction [m].
DISTANCE_BINS = (0, 50, 100, 200, 300, 500, 1000)


def campaign_table(camp: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per miss-distance bin: devils passing, found, and the found ones' median errors."""
    out = []
    for lo, hi in itertools.pairwise(DISTANCE_BINS):
        sel = [r for r in camp if r["in_window"] and lo <= r["miss"] < hi]
        got = [r for r in sel if r["found"]]
        out.append(
            {
                "miss_m": f"{lo}-{hi}",
                "devils": len(sel),
                "found": len(got),
                "track_error_m": _median([r["track_error"] for r in got], False),
                "speed_error": _median([r["speed_error"] for r in got], False),
                "heading_error_deg": _median([r["heading_error_deg"] for r in got], False),
                "charge_error": _median([r["charge_error"] for r in got], False),
            }
        )
    return out


def docs_text(
    targets: Sequence[Mapping[str, Any]],
    camp: Sequence[Mapping[str, Any]],
    summary: Mapping[str, Any],
    rows: Sequence[Mapping[str, Any]] = (),
) -> str:
    """The generated block of docs/anomaly.md (``rows``: every run's rows, for the misses)."""
    d = summary["design"]
    walls = summary["wall_s"]
    lines = [
        f"Seeds {d['seeds'][0]}-{d['seeds'][-1]} ({len(d['seeds'])} per arm), "
        f"{len(d['sols'])} campaign sols; {summary['runs']} runs, wall "
        f"{walls['targets']:.0f} s (targets) + {walls['campaign']:.0f} s (campaign) on "
        f"{summary['workers']} workers"
        + (
            f" (resumed: {summary['runs_resumed']} runs finished in an earlier sitting; the "
            "walls are summed over the sittings)"
            if summary.get("runs_resumed")
            else ""
        )
        + ".",
        "",
        markdown_targets(targets),
        "",
        *([misses, ""] if (misses := misses_text(rows)) else []),
        f"Campaign: {summary['campaign_devils']} devils over {summary['campaign_sols']} sols "
        f"of {d['window_s'] / 3600:g} h on the 1 km² site, "
        f"{sum(int(r['found']) for r in camp)} found, "
        f"{sum(int(r['false_detections']) for r in _first_per_run(camp))} false tracks"
        + _joined(summary)
        + " (per miss distance from the array's centre; errors are medians of the found ones):",
        "",
        "| miss [m] | devils | found | track error [m] | speed error | heading error | "
        "charge error |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in campaign_table(camp):
        lines.append(
            f"| {row['miss_m']} | {row['devils']} | {row['found']} | "
            f"{_fmt(row['track_error_m'], nd=3)} | {_fmt(row['speed_error'], '%', 100)} | "
            f"{_fmt(row['heading_error_deg'], 'deg')} | {_fmt(row['charge_error'], '%', 100)} |"
        )
    return "\n".join(lines) + "\n"


def misses_text(rows: Sequence[Mapping[str, Any]]) -> str:
    """Where the two-devil targets missed (a run without both devils within FOUND_WITHIN):
    per run, the devils' separation and each devil's error; and the one-static-devil
    comparison seed by seed. Empty when nothing missed and no comparison was run."""
    out = []
    for part, label in (("pair", "two passing devils"), ("static_pair", "two static devils")):
        runs: dict[int, list[Mapping[str, Any]]] = {}
        for r in _select(rows, part=part):
            runs.setdefault(r["seed"], []).append(r)
        missed = []
        for seed, devs in sorted(runs.items()):
            errs = [d["track_error"] if d["found"] else None for d in devs]
            if all(e is not None and e <= FOUND_WITHIN for e in errs) or len(devs) != 2:
                continue
            a, b = devs
            apart = math.hypot(a["devil_x"] - b["devil_x"], a["devil_y"] - b["devil_y"])
            spelt = ", ".join("not found" if e is None else f"{e:.1f} m" for e in errs)
            missed.append(f"seed {seed} ({apart:.1f} m apart: {spelt})")
        if missed:
            out.append(f"Runs of {label} that missed: " + "; ".join(missed) + ".")
    one = {arm: {r["seed"]: r["track_error"] for r in _select(rows, part="static_one", arm=arm)}
           for arm in ("multi", "nls")}  # fmt: skip
    seeds = sorted(set(one["multi"]) & set(one["nls"]))
    pairs = [(one["multi"][s], one["nls"][s]) for s in seeds]
    pairs = [(m, n) for m, n in pairs if m is not None and n is not None]
    if pairs:
        d = [m - n for m, n in pairs]
        out.append(
            "One static devil, `multi` − `nls` final error seed by seed: median "
            f"{_median(d):+.3f} m (range {min(d):+.3f} to {max(d):+.3f}), `multi` closer in "
            f"{sum(x < 0 for x in d)} of {len(d)} seeds."
        )
    return "\n\n".join(out)


def _joined(summary: Mapping[str, Any]) -> str:
    """The campaign's tracks joined across listening events (summaries that count them)."""
    n = summary.get("campaign_joined")
    if n is None:
        return ""
    return f", {n} track{'' if n == 1 else 's'} joined across listening events"


def _first_per_run(camp: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    seen, out = set(), []
    for r in camp:
        if r["seed"] not in seen:
            seen.add(r["seed"])
            out.append(r)
    return out


# ---------------------------------------------------------------------------- figures
def figure_campaign_tracks(record: Mapping[str, Any] | None, path: Path) -> None:
    """One campaign sol: the true devils' tracks over their lifetimes, the array's posts, and
    the tracks fitted (over the fit's window)."""
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    if record is not None:
        w = record["params"]["width"] * record["params"]["cell_size"]
        for j, d in enumerate(record["devils"]):
            life = d["lifetime"] if d["lifetime"] is not None else 600.0
            t = np.linspace(0.0, life, 50)
            ax.plot(d["x"] + d["vx"] * t, d["y"] + d["vy"] * t, color="tab:orange", lw=2)
            ax.plot(d["x"], d["y"], "o", color="tab:orange", ms=4)
            ax.annotate(str(j), (d["x"], d["y"]), fontsize=7)
        for s in record.get("passes", []):
            t = np.linspace(-60.0, 60.0, 20)
            ax.plot(s["x"] + s["vx"] * t, s["y"] + s["vy"] * t, "--", color="tab:blue", lw=1)
        posts = np.array(record["posts"])
        ax.plot(posts[:, 0], posts[:, 1], "k^", ms=6, label="array posts")
        ax.set_xlim(0, w)
        ax.set_ylim(0, w)
        ax.plot([], [], color="tab:orange", lw=2, label="true devils (birth: dot)")
        ax.plot([], [], "--", color="tab:blue", label="fitted tracks (+-60 s about t_ref)")
        ax.legend(fontsize=7, loc="upper right")
        ax.set_title(f"campaign sol {record['seed']}: devils over the site, the array", fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _save(fig, path)


def figure_error_vs_speed(camp: Sequence[Mapping[str, Any]], path: Path) -> None:
    """Campaign: each found devil's track error against its speed (colour: miss distance)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    got = [r for r in camp if r["found"] and r["track_error"] is not None]
    if got:
        sc = ax.scatter(
            [r["devil_speed"] for r in got],
            [max(r["track_error"], 1e-3) for r in got],
            c=[r["miss"] for r in got],
            cmap="viridis",
            s=18,
        )
        fig.colorbar(sc, ax=ax, label="miss distance from the array's centre [m]")
        ax.set_yscale("log")
    ax.axhline(5.0, color="k", lw=0.6, ls=":")
    ax.set_xlabel("devil speed [m/s]")
    ax.set_ylabel("track error at closest approach [m]")
    ax.set_title(f"campaign: {len(got)} devils found", fontsize=9)
    _save(fig, path)


def figure_detected_vs_distance(camp: Sequence[Mapping[str, Any]], path: Path) -> None:
    """Campaign: the fraction of devils found per miss distance from the array's centre."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    table = campaign_table(camp)
    x = np.arange(len(table))
    frac = [r["found"] / r["devils"] if r["devils"] else 0.0 for r in table]
    ax.bar(x, frac, color="tab:blue")
    for i, r in enumerate(table):
        ax.annotate(
            f"{r['found']}/{r['devils']}", (i, frac[i]), ha="center", va="bottom", fontsize=8
        )
    ax.set_xticks(x, [r["miss_m"] for r in table])
    ax.set_ylim(0, 1.1)
    ax.set_xlabel("closest approach to the array's centre [m]")
    ax.set_ylabel("fraction found")
    ax.set_title("campaign: devils found against distance from the array", fontsize=9)
    _save(fig, path)


def _save(fig: plt.Figure, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
