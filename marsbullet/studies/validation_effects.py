"""Per-seed effects, components and completion of the validation study (the analysis plan in
docs/validation.md; constants in :mod:`marsbullet.studies.plan`).

Every run of the design becomes one *run row* (``runs.csv``): its configuration, its status
(``ok``, ``failed``, ``not run``, or ``not in the committed outputs`` when re-stated from a
reference folder without its stores) and the metrics the findings use. The findings are
computed from run rows only, so a committed ``runs.csv`` is enough to re-state every verdict.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.report import inference
from marsbullet.report.verdicts import Component, component
from marsbullet.studies import plan

EARLY_STEPS = 3  # F6: "early in a run" = the first three brain steps

#: The parameters that tell the runs of one sweep apart (with the seed).
KEYS = {
    "exploration": ("body", "strategy", "robots"),
    "anomaly": ("body", "map", "robots", "share"),
    "terrain": ("radios", "strategy", "robots"),
    "radio": ("body", "radio", "meeting", "strategy", "robots"),  # studies.radio
}
RUN_COLUMNS = (
    "sweep",
    "body",
    "strategy",
    "robots",
    "map",
    "share",
    "radios",
    "seed",
    "status",
    "termination",
    "completed",
    "steps",
    "moves_per_cell",
    "path_per_cell",
    "mean_unique",
    "peak_unique",
    "error_mean",
    "error_early",
    "sim_time_s",
    "wall_s",
    "requests",
    "exchanges",
    "aborted_meetings",
)
OK = "ok"
NOT_RUN = "not run"
NOT_COMMITTED = "not in the committed outputs"
RADIO_LABELS = {True: "line of sight", "data": "line of sight, data link only", False: "range only"}
LOS, RANGE, DATA = RADIO_LABELS[True], RADIO_LABELS[False], RADIO_LABELS["data"]


def _nan(v: Any) -> float:
    return math.nan if v is None or v == "" else float(v)


def _error_curve(rec: dict[str, Any]) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in rec["distance_error"]], dtype=float)


def run_row(
    sweep: str,
    params: dict[str, Any],
    seed: int,
    status: str,
    record: dict[str, Any] | None,
    map_labels: dict[str, str],
) -> dict[str, Any]:
    """One run of the design as a row; metrics empty unless ``status`` is ok."""
    radios = params.get("radio_line_of_sight") if sweep == "terrain" else None
    row: dict[str, Any] = dict.fromkeys(RUN_COLUMNS, "")
    row.update(
        sweep=sweep,
        body=params.get("body", "physics" if sweep == "terrain" else ""),
        strategy=params.get("strategy", ""),
        robots=int(params["robots"]),
        map=map_labels.get(str(params.get("map")), "") if sweep == "anomaly" else "",
        share=params.get("share", "") if sweep == "anomaly" else "",
        radios=RADIO_LABELS[radios] if sweep == "terrain" else "",
        seed=int(seed),
        status=status,
    )
    if status != OK or record is None:
        return row
    if sweep == "anomaly":
        curve = _error_curve(record)
        with np.errstate(all="ignore"):
            row["error_mean"] = float(np.nanmean(curve)) if curve.size else math.nan
            row["error_early"] = float(np.nanmean(curve[:EARLY_STEPS])) if curve.size else math.nan
        row["completed"] = True  # a fixed number of steps: every run that ran is complete
        row["termination"] = "steps"
    else:
        unique = record.get("mean_unique_data") or []
        peaks = record.get("series", {}).get("max_unique_data") or []
        row.update(
            termination=record.get("termination", ""),
            completed=bool(record["completed"]),
            steps=int(record["steps"]),
            moves_per_cell=float(record["movement_per_cell"]),
            # path length in cell sizes per cell seen (diagonal sqrt 2 on the grid, distance /
            # cell size on physics); records made before it was recorded have none
            path_per_cell=_nan(record.get("path_per_cell")),
            mean_unique=float(np.mean(unique)) if unique else math.nan,
            peak_unique=float(np.max(peaks)) if peaks else math.nan,
            requests=record.get("requests", ""),
            exchanges=record.get("exchanges", ""),
            aborted_meetings=record.get("aborted_meetings", ""),
        )
    row["sim_time_s"] = record.get("sim_time", "")
    row["wall_s"] = (record.get("timing") or {}).get("wall_s", "")
    return row


def tasks(texts: dict[str, str]) -> list[tuple[str, dict[str, Any], int, str]]:
    """Every run of the design's sweep files ``texts`` (sweep -> TOML, the study's
    ``sweep_texts``): (sweep, params, seed, store key)."""
    from marsbullet.sweep import parse_sweep

    out = []
    for name, text in texts.items():
        for t in parse_sweep(text, f"validation/{name}").tasks:
            out.append((name, t.params, t.seed, t.key))
    return out


def map_labels(d: Any) -> dict[str, str]:
    return {str(spec): label for label, spec in d.anomaly_maps.items()}


def design_commits(
    d: Any, out: Path, texts: dict[str, str], stores: dict[str, str]
) -> list[tuple[str, dict[str, Any], int, dict | None]]:
    """Every run of the design (its sweep files ``texts``) and its commit in the stores under
    ``out/stores`` (None: not run): (sweep, params, seed, commit); ``stores``: sweep -> store
    folder, where one is shared."""
    from marsbullet.sweep import ResultStore

    commits: dict[Path, dict[str, dict]] = {}
    found = []
    for sweep, params, seed, key in tasks(texts):
        store = out / "stores" / stores.get(sweep, sweep)
        if store not in commits:
            commits[store] = (
                {c["key"]: c for c in ResultStore(store).commits()} if store.exists() else {}
            )
        found.append((sweep, params, seed, commits[store].get(key)))
    return found


def design_rows(d: Any, found: list[tuple[str, dict, int, dict | None]]) -> list[dict[str, Any]]:
    """Every run of the design with its status, from :func:`design_commits` of ``d``."""
    labels = map_labels(d)
    rows = []
    for sweep, params, seed, c in found:
        status = NOT_RUN if c is None else str(c["status"])
        rows.append(run_row(sweep, params, seed, status, c["record"] if c else None, labels))
    return rows


#: Per-run columns of the per-part tables beside runs.csv's (``{part}_runs.csv``).
ROVER_COLUMNS = (
    "tipped",
    "fell_through_terrain",
    "stranded",
    "lost",
    "lost_causes",
    "unreachable_cells",
    "keep_out_cells",
    "cell_crossings",
    "distance_driven",
    "lost_unique_data",
    "detours",
    "refused_passes",
    "kinematic_share",
    "stall_reason",
    "peak_rss_mb",
)
ANOMALY_COLUMNS = (
    "final_distance_error",
    "final_strength_error",
    "distance_driven",
    "tipped",
    "fell_through_terrain",
    "failed_moves",
)
PART_COLUMNS = {
    "exploration": ("body", "strategy", "robots", "seed", "status"),
    "terrain": ("radios", "strategy", "robots", "seed", "status"),
    "anomaly": ("body", "map", "robots", "share", "seed", "status"),
}
_METRICS = {
    "exploration": (
        "termination", "completed", "steps", "moves_per_cell", "path_per_cell", "mean_unique",
        "peak_unique", "requests", "exchanges", "aborted_meetings", "sim_time_s", "wall_s",
    ),
    "anomaly": ("error_mean", "error_early", "sim_time_s", "wall_s"),
}  # fmt: skip
_METRICS["terrain"] = _METRICS["exploration"]


def _losses(record: dict[str, Any]) -> str:
    """Every lost rover of a run as ``cause@x,y(Lh, manoeuvre)``, ``;`` between them."""
    out = []
    for x in record.get("lost_rovers") or []:
        cell = "{},{}".format(*x["cell"]) if x.get("cell") else "?"
        out.append(f"{x.get('cause')}@{cell}(L{x.get('hazard')}, {x.get('manoeuvre')})")
    return "; ".join(out)


def part_rows(
    found: list[tuple[str, dict, int, dict | None]], labels: dict[str, str]
) -> dict[str, list[dict[str, Any]]]:
    """One row per design run of each part (``exploration_runs.csv``, ``terrain_runs.csv``,
    ``anomaly_runs.csv``): configuration, status, the metrics of runs.csv and, per physics
    run, its rovers (tipped, fallen through, stranded, lost with causes) and cost."""
    out: dict[str, list[dict[str, Any]]] = {s: [] for s in PART_COLUMNS}
    for sweep, params, seed, c in found:
        status = NOT_RUN if c is None else str(c["status"])
        rec = c["record"] if c is not None and status == OK else None
        base = run_row(sweep, params, seed, status, rec, labels)
        row = {k: base[k] for k in (*PART_COLUMNS[sweep], *_METRICS[sweep])}
        extra = ANOMALY_COLUMNS if sweep == "anomaly" else ROVER_COLUMNS
        row.update(dict.fromkeys(extra, ""))
        physics = base["body"] == "physics"
        if rec is not None and sweep == "anomaly":
            row.update({k: rec.get(k, "") for k in ANOMALY_COLUMNS[:3]})
            if physics:
                row["tipped"] = rec.get("tipped", "")
                row["fell_through_terrain"] = rec.get("fell_through_terrain", "")
                failed = rec.get("failed_moves") or {}
                row["failed_moves"] = sum(int(v) for v in failed.values()) if failed else 0
        elif rec is not None:
            row.update(
                unreachable_cells=rec.get("unreachable_cells", ""),
                lost_unique_data=rec.get("lost_unique_data", ""),
                stall_reason=rec.get("stall_reason") or "",
            )
            if physics:
                row.update(
                    tipped=rec.get("tipped", ""),
                    fell_through_terrain=rec.get("fell_through_terrain", ""),
                    stranded=len(rec.get("stranded_robots") or []),
                    lost=len(rec.get("lost_rovers") or []),
                    lost_causes=_losses(rec),
                    keep_out_cells=(rec.get("unreachable") or {}).get("keep_out", ""),
                    cell_crossings=rec.get("cell_crossings", ""),
                    distance_driven=rec.get("distance_driven", ""),
                    detours=rec.get("detours", ""),
                    refused_passes=rec.get("refused_passes", ""),
                    kinematic_share=rec.get("kinematic_share", ""),
                    peak_rss_mb=(rec.get("timing") or {}).get("peak_rss_mb", ""),
                )
        out[sweep].append({k: _csv_value(k, v) for k, v in row.items()})
    return out


def _key(row: dict[str, Any]) -> tuple:
    return (row["sweep"], *(row[k] for k in KEYS[row["sweep"]]), int(row["seed"]))


def _from_csv(row: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = dict(row)
    out["robots"], out["seed"] = int(row["robots"]), int(row["seed"])
    out["share"] = {"True": True, "False": False}.get(row["share"], "")
    out["completed"] = {"True": True, "False": False}.get(row["completed"], "")
    for k in ("steps", "moves_per_cell", "mean_unique", "peak_unique", "error_mean"):
        out[k] = _nan(row[k])
    out["path_per_cell"] = _nan(row.get("path_per_cell"))  # not in older runs.csv
    out["error_early"] = _nan(row["error_early"])
    return out


def rows_from_outputs(d: Any, folder: Path, texts: dict[str, str]) -> list[dict[str, Any]]:
    """The design's runs from a reference folder without stores: its ``runs.csv``, or (older
    references) the exploration runs of ``exploration_pairs.csv``, which also are the terrain
    sweep's line-of-sight runs. Runs in neither: ``not in the committed outputs``. ``texts``:
    the design's sweep files, as for :func:`tasks`."""
    found: dict[tuple, dict[str, Any]] = {}
    if (folder / "runs.csv").is_file():
        with (folder / "runs.csv").open() as fh:
            for r in csv.DictReader(fh):
                row = _from_csv(r)
                found[_key(row)] = row
    elif (folder / "exploration_pairs.csv").is_file():
        with (folder / "exploration_pairs.csv").open() as fh:
            for p in csv.DictReader(fh):
                for body in ("grid", "physics"):
                    row = dict.fromkeys(RUN_COLUMNS, "")
                    end = p[f"{body}_termination"]
                    row.update(
                        sweep="exploration",
                        body=body,
                        strategy=p["strategy"],
                        robots=int(p["robots"]),
                        seed=int(p["seed"]),
                        status=OK,
                        termination=end,
                        completed=end == "completed",
                        steps=float(p[f"{body}_steps"]),
                        moves_per_cell=float(p[f"{body}_moves_per_cell"]),
                        mean_unique=math.nan,  # not in the older outputs
                        sim_time_s=p.get("sim_time_s", "") if body == "physics" else "",
                        wall_s=p.get("wall_s", "") if body == "physics" else "",
                    )
                    found[_key(row)] = row
                    if body == "physics":  # the terrain sweep's line-of-sight run
                        found[_key({**row, "sweep": "terrain", "radios": LOS})] = {
                            **row,
                            "sweep": "terrain",
                            "radios": LOS,
                        }
    labels = map_labels(d)
    rows = []
    for sweep, params, seed, _ in tasks(texts):
        row = run_row(sweep, params, seed, NOT_COMMITTED, None, labels)
        rows.append(found.get(_key(row), row))
    return rows


def design_of(d: Any, folder: Path) -> Any:
    """``d`` with the seeds and robot counts a reference folder's ``summary.json`` says it was
    made with (its runs are judged against the design they ran, not today's)."""
    try:
        made = json.loads((folder / "summary.json").read_text())["design"]
    except (OSError, ValueError, KeyError):
        return d
    keep = ("explore_seeds", "anomaly_seeds", "terrain_seeds", "explore_robots")
    keep += ("anomaly_robots", "terrain_robots")
    return replace(
        d,
        **{k: tuple(made[k]) if isinstance(made[k], list) else made[k] for k in keep if k in made},
    )


# ---------------------------------------------------------------------- components
Arm = tuple  # the values of KEYS[sweep], in order
Terms = list[tuple[float, Arm]]


def _arms(f: plan.FindingPlan, d: Any) -> list[tuple[str, str, list[tuple[Terms, Arm]]]]:
    """(finding row, component, [(effect terms, baseline arm) of the reference side, of the
    test side]) for every component of ``f`` in design ``d``."""
    out = []
    if f.sweep == "exploration":
        counts = tuple(d.explore_robots)
        if f.key == "F2":
            lo, hi = min(counts), max(counts)
            for s in ("base", "rendezvous"):
                sides = [([(1.0, (b, s, lo)), (-1.0, (b, s, hi))], (b, s, lo)) for b in f.sides]
                out.append((f.key, f"strategy={s}", sides))
            return out
        if f.key == "F4":
            counts = tuple(n for n in counts if n >= 2) or counts
        for n in counts:
            sides = [
                ([(1.0, (b, "base", n)), (-1.0, (b, "rendezvous", n))], (b, "base", n))
                for b in f.sides
            ]
            out.append((f.key, f"robots={n}", sides))
        return out
    if f.sweep == "anomaly":
        counts = tuple(d.anomaly_robots)
        for label in d.anomaly_maps:
            row = f"{f.key} ({label})"
            if f.key == "F7":
                lo, hi = min(counts), max(counts)
                sides = [
                    (
                        [
                            (1.0, (b, label, hi, False)),
                            (-1.0, (b, label, hi, True)),
                            (-1.0, (b, label, lo, False)),
                            (1.0, (b, label, lo, True)),
                        ],
                        (b, label, lo, False),
                    )
                    for b in f.sides
                ]
                out.append((row, f"robots={hi}-{lo}", sides))
                continue
            for n in counts:
                first = (f.key == "F5") is True  # F5: not shared - shared; F6: the reverse
                sides = [
                    (
                        [(1.0, (b, label, n, not first)), (-1.0, (b, label, n, first))],
                        (b, label, n, False),
                    )
                    for b in f.sides
                ]
                out.append((row, f"robots={n}", sides))
        return out
    for n in d.terrain_robots:
        if f.key == "T4":
            sides = [
                ([(1.0, (LOS, "base", n)), (-1.0, (DATA, "rendezvous", n))], (LOS, "base", n)),
                ([(1.0, (LOS, "base", n)), (-1.0, (LOS, "rendezvous", n))], (LOS, "base", n)),
            ]
        else:
            sides = [
                ([(1.0, (r, "base", n)), (-1.0, (r, "rendezvous", n))], (r, "base", n))
                for r in (RANGE, LOS)
            ]
        out.append((f.key, f"robots={n}", sides))
    return out


def _label(sweep: str, arm: Arm) -> str:
    parts = dict(zip(KEYS[sweep], arm, strict=True))
    n = parts.pop("robots")
    share = parts.pop("share", None)
    text = ", ".join(str(v) for v in parts.values()) + f", {n} robot{'s' * (n != 1)}"
    return text + ("" if share is None else ", shared" if share else ", not shared")


def _seeds(d: Any, sweep: str) -> list[int]:
    return list(
        range(
            {"exploration": d.explore_seeds, "anomaly": d.anomaly_seeds}.get(sweep, d.terrain_seeds)
        )
    )


def _spans(seeds: Iterable[int]) -> str:
    """2, 3, 4, 7 -> '2-4, 7'."""
    s = sorted(seeds)
    out, start = [], None
    for i, v in enumerate(s):
        start = v if start is None else start
        if i + 1 == len(s) or s[i + 1] != v + 1:
            out.append(f"{start}" if start == v else f"{start}-{v}")
            start = None
    return ", ".join(out)


def _value(
    idx: dict[tuple, dict], f: plan.FindingPlan, arm: Arm, seed: int, metric: str = ""
) -> tuple[float, str]:
    """(value, "") or (nan, why it is left out); ``metric``: in place of ``f.metric``."""
    metric = metric or f.metric
    row = idx.get((f.sweep, *arm, seed))
    if row is None or row["status"] != OK:
        return math.nan, NOT_RUN if row is None else str(row["status"])
    if f.needs_completed and row["completed"] is not True:
        return math.nan, str(row["termination"] or "did not complete")
    v = _nan(row.get(metric))
    return (v, "") if math.isfinite(v) else (math.nan, f"no {metric} in the outputs")


def components(d: Any, rows: list[dict[str, Any]]) -> list[Component]:
    """Every component of every finding (raw p-values; :func:`verdicts.adjust` corrects)."""
    idx = {_key(r): r for r in rows}
    return [
        paired_component(f, finding, name, sides, idx, _seeds(d, f.sweep))
        for f in plan.FINDINGS
        for finding, name, sides in _arms(f, d)
    ]


def paired_component(
    f: plan.FindingPlan,
    finding: str,
    name: str,
    sides: list[tuple[Terms, Arm]],
    idx: dict[tuple, dict[str, Any]],
    design_seeds: list[int],
) -> Component:
    """One component of ``f``: the per-seed effect (terms) and baseline of each of the two
    ``sides`` over the seeds every arm has a usable run of, and which runs were left out and
    why (``idx``: run rows by :func:`_key`, the sweep ``f.sweep``)."""
    arms = sorted({a for terms, base in sides for a in [base, *(x for _, x in terms)]})
    values = {a: {s: _value(idx, f, a, s) for s in design_seeds} for a in arms}
    note = ""
    missing = f"no {f.metric} in the outputs"
    if f.fallback and any(w == missing for a in arms for _, w in values[a].values()):
        # a folder made before the metric was recorded: the whole component by the fallback
        # (one metric on both sides and every seed), said in the row
        values = {a: {s: _value(idx, f, a, s, f.fallback) for s in design_seeds} for a in arms}
        note = f"{f.fallback} in place of {f.metric} (not in these outputs)"
    used = [s for s in design_seeds if all(not values[a][s][1] for a in arms)]
    per_seed: dict[str, list[int]] = defaultdict(list)  # every run of a seed: one why
    per_run: dict[tuple[str, str], list[int]] = defaultdict(list)
    for s in design_seeds:
        why = [(a, values[a][s][1]) for a in arms if values[a][s][1]]
        if len(why) == len(arms) and len({w for _, w in why}) == 1:
            per_seed[why[0][1]].append(s)
        else:
            for a, w in why:
                per_run[(_label(f.sweep, a), w)].append(s)
    left = [note] if note else []
    left += [f"seeds {_spans(v)}: {w}" for w, v in per_seed.items()]
    left += [f"{lab} {w} (seeds {_spans(v)})" for (lab, w), v in per_run.items()]

    def side(terms: Terms, base: Arm) -> tuple[list[float], list[float]]:
        e = [sum(w * values[a][s][0] for w, a in terms) for s in used]
        return e, [values[base][s][0] for s in used]

    return component(
        finding,
        name,
        side(*sides[0]),
        side(*sides[1]),
        margin=f.margin,
        level=plan.LEVEL,
        runs_used=len(arms) * len(used),
        runs_design=len(arms) * len(design_seeds),
        left_out="; ".join(left),
        labels=f.sides,
    )


# ---------------------------------------------------------------------- completion
def completion(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per sweep (exploration, terrain), side and configuration: runs, completion probability
    with its exact interval, and time to finish with stalled runs censored (Kaplan-Meier
    median; mean restricted to tau, the shortest of the configuration's longest times)."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        if r["sweep"] == "anomaly":
            continue
        side = r["body"] if r["sweep"] == "exploration" else r["radios"]
        groups[(r["sweep"], r["strategy"], r["robots"], side)].append(r)
    tau: dict[tuple, float] = {}
    for (sweep, strategy, n, _), rs in groups.items():
        times = [float(r["steps"]) for r in rs if r["status"] == OK]
        if times:
            k = (sweep, strategy, n)
            tau[k] = min(tau.get(k, math.inf), max(times))
    out = []
    for (sweep, strategy, n, side), rs in sorted(groups.items(), key=lambda kv: str(kv[0])):
        ran = [r for r in rs if r["status"] == OK]
        failed = [r for r in rs if r["status"] not in (OK, NOT_RUN, NOT_COMMITTED)]
        done = [r for r in ran if r["completed"] is True]
        tried = len(ran) + len(failed)
        lo, hi = inference.clopper_pearson(len(done), tried, plan.LEVEL)
        t = [float(r["steps"]) for r in ran]
        e = [r["completed"] is True for r in ran]
        k = (sweep, strategy, n)
        out.append(
            {
                "sweep": sweep,
                "side": side,
                "strategy": strategy,
                "robots": n,
                "design_runs": len(rs),
                "not_run": len(rs) - tried,
                "failed": len(failed),
                "ran": len(ran),
                "completed": len(done),
                "censored": len(ran) - len(done),
                "p_complete": round(len(done) / tried, 4) if tried else math.nan,
                "p_low": round(lo, 4) if tried else math.nan,
                "p_high": round(hi, 4) if tried else math.nan,
                "km_median_steps": inference.km_median(t, e) if t else math.nan,
                "rmst_steps": round(inference.restricted_mean(t, e, tau[k]), 1) if t else math.nan,
                "tau_steps": tau.get(k, math.nan),
                # how every run of the design ended, or why it has no record
                "ends": ", ".join(
                    f"{v} {c}"
                    for c, v in sorted(
                        _count(
                            str(r["termination"]) if r["status"] == OK else str(r["status"])
                            for r in rs
                        ).items()
                    )
                ),
            }
        )
    return out


def _count(items: Iterable[str]) -> dict[str, int]:
    out: dict[str, int] = defaultdict(int)
    for i in items:
        out[i] += 1
    return dict(out)


def _csv_value(key: str, value: Any) -> Any:
    """A run row's value as ``runs.csv`` holds it: a missing number (NaN) is empty and a
    whole step count an integer, so a folder re-stated from its own runs.csv writes the same
    bytes as the run that wrote it from the stores."""
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        if key == "steps" and value.is_integer():
            return int(value)
    return value


def write_runs(
    rows: list[dict[str, Any]], path: Path, columns: tuple[str, ...] = RUN_COLUMNS
) -> None:
    from marsbullet.report.validation import write_csv

    write_csv([{k: _csv_value(k, r[k]) for k in columns} for r in rows], path)
