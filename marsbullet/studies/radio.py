"""The radio study: which part of F4's reversal on the physics body is the
radio and which the rovers, and do meeting points chosen for the link give the paper's finding
back? (``marsbullet reproduce radio [--quick] [--out DIR]``)

One sweep through the resumable sweep runner (store ``DIR/stores/radio``): the exploration
findings F1-F4 of the validation study's analysis plan (:mod:`marsbullet.studies.plan`) on
both bodies under three radios, the rendezvous runs with the paper's meetings and with
``meeting = link``:

* ``paper``: range only, on both bodies (``radio_line_of_sight = false``: the paper's links);
* ``ray``: one clear ray between the antennas on both bodies (the grid over the physics
  body's heights; the physics body PyBullet's ray) - what the validation study's
  line-of-sight runs had;
* ``uhf``: the 401 MHz link budget with terrain diffraction and shadowing on both bodies.

Every arm (body, radio, meeting) is compared with the paper's own setting reproduced on the
grid (grid, ``paper``, paper meetings): per component, the paired per-seed effect on both,
Holm across every component of the report, the verdicts of the plan (holds, weakens,
vanishes, reverses, inconclusive). Docs: docs/radio.md, "The F4 question".
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.report import validation as report
from marsbullet.report.verdicts import Component, adjust, components_markdown, finding_rows
from marsbullet.studies import plan
from marsbullet.studies import validation_effects as effects

#: The study's radios: run parameters of each on both bodies.
RADIOS: dict[str, dict[str, Any]] = {
    "paper": {"radio": "paper", "radio_line_of_sight": False},
    "ray": {"radio": "ray"},
    "uhf": {"radio": "uhf"},
}
MEETINGS = ("paper", "link")
BODIES = ("grid", "physics")
#: The paper's setting on the grid: what every arm is compared with.
REFERENCE = ("grid", "paper", "paper")
FINDINGS = ("F1", "F2", "F3", "F4")
RUN_COLUMNS = (*effects.RUN_COLUMNS[:2], "radio", "meeting", *effects.RUN_COLUMNS[2:])
QUICK_SIDE = 16  # cells a side of the quick map (a 32 m site where rays are cut: ~31 % of pairs)
QUICK_MAP_SEED = 7


@dataclass(frozen=True)
class RadioDesign:
    quick: bool
    map: str
    robots: tuple[int, ...]
    seeds: int
    connection_time: float
    timeout: float  # [s] per run: a stalled physics run fails, the study goes on
    bodies: tuple[str, ...] = BODIES  # ("grid",): the grid half alone (minutes, not days)


def design(quick: bool, out: Path, bodies: tuple[str, ...] = BODIES) -> RadioDesign:
    """The quick design (a small generated map, 3 seeds) or the full one (the canonical
    rugged map, 2-5 robots, the plan's 20 seeds), on ``bodies``."""
    if not quick:
        seeds = plan.SEEDS["exploration"]
        return RadioDesign(False, "rugged", (2, 3, 4, 5), seeds, 400.0, 7200.0, bodies)
    quick_map = write_quick_map(out / "maps")
    return RadioDesign(True, quick_map, (2, 3), plan.QUICK_SEEDS, 40.0, 900.0, bodies)


def write_quick_map(folder: Path) -> str:
    """The quick design's map (seeded: a rerun writes the same file)."""
    from marsbullet.core.seeding import Streams
    from marsbullet.terrain.maps import generate_rugged, save_npz

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"rugged{QUICK_SIDE}.npz"
    if not path.exists():
        save_npz(generate_rugged(Streams(QUICK_MAP_SEED), QUICK_SIDE, QUICK_SIDE), path)
    return str(path)


def cases() -> list[dict[str, Any]]:
    """Per radio: the base-station runs (no meetings) and the rendezvous runs with each
    meeting rule."""
    out = []
    for params in RADIOS.values():
        out.append({**params, "strategy": "base"})
        for meeting in MEETINGS:
            out.append({**params, "strategy": "rendezvous", "meeting": meeting})
    return out


def sweep_text(d: RadioDesign) -> str:
    text = (
        'name = "radio"\ncommand = "explore"\n'
        f"seeds = {d.seeds}\ntimeout = {d.timeout}\n\n[fixed]\n"
        f"map = {json.dumps(d.map)}\nconnection_time = {d.connection_time}\n\n[grid]\n"
        f"body = {json.dumps(list(d.bodies))}\nrobots = {json.dumps(list(d.robots))}\n"
    )
    for case in cases():
        text += "\n[[cases]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in case.items())
    return text


def _tasks(d: RadioDesign):
    from marsbullet.sweep import parse_sweep

    return parse_sweep(sweep_text(d), "radio").tasks


def run_rows(d: RadioDesign, store: Path) -> list[dict[str, Any]]:
    """Every run of the design as a row (status ``not run`` for runs the store lacks)."""
    from marsbullet.sweep import ResultStore

    commits = {c["key"]: c for c in ResultStore(store).commits()} if store.exists() else {}
    rows = []
    for t in _tasks(d):
        c = commits.get(t.key)
        status = effects.NOT_RUN if c is None else str(c["status"])
        row = effects.run_row("exploration", t.params, t.seed, status, c and c["record"], {})
        row.update(
            sweep="radio",
            radio=t.params.get("radio", "paper"),
            meeting=t.params.get("meeting", "paper"),
        )
        rows.append(row)
    return rows


# ---------------------------------------------------------------------- analysis
def arms(bodies: tuple[str, ...] = BODIES) -> list[tuple[str, str, str]]:
    """Every (body, radio, meeting) compared with :data:`REFERENCE`, the reference first."""
    out = [(b, r, m) for b in bodies for r in RADIOS for m in MEETINGS]
    out.remove(REFERENCE)
    return [REFERENCE, *out]


def arm_label(arm: tuple[str, str, str]) -> str:
    body, radio, meeting = arm
    return f"{body}, {radio}" + (", link meetings" if meeting == "link" else "")


def _sides(key: str, arm: tuple[str, str, str], n_or_s, robots: tuple[int, ...]):
    """(effect terms, baseline arm) on one arm: F1, F3, F4 base - rendezvous at ``n``
    robots; F2 fewest - most robots of strategy ``s``. Base runs have no meetings."""
    body, radio, meeting = arm

    def run(strategy: str, n: int) -> tuple:
        return (body, radio, meeting if strategy == "rendezvous" else "paper", strategy, n)

    if key == "F2":
        lo, hi = min(robots), max(robots)
        return [(1.0, run(n_or_s, lo)), (-1.0, run(n_or_s, hi))], run(n_or_s, lo)
    return [(1.0, run("base", n_or_s)), (-1.0, run("rendezvous", n_or_s))], run("base", n_or_s)


def components(d: RadioDesign, rows: list[dict[str, Any]]) -> list[Component]:
    """Every finding's components on every arm against the reference (raw p-values)."""
    idx = {effects._key(r): r for r in rows}
    seeds = list(range(d.seeds))
    out = []
    for key in FINDINGS:
        f = plan.finding(key)
        for arm in arms(d.bodies)[1:]:
            g = replace(f, sweep="radio", sides=(arm_label(REFERENCE), arm_label(arm)))
            if key == "F2":
                # base runs have no meetings: a link arm's base component is its paper arm's
                parts = ["rendezvous"] if arm[2] == "link" else ["base", "rendezvous"]
                names = [f"strategy={s}" for s in parts]
            else:
                parts = list(d.robots)
                names = [f"robots={n}" for n in parts]
            for part, name in zip(parts, names, strict=True):
                sides = [_sides(key, REFERENCE, part, d.robots), _sides(key, arm, part, d.robots)]
                finding = f"{key} [{arm_label(arm)}]"
                out.append(effects.paired_component(g, finding, name, sides, idx, seeds))
    return out


def analyse(d: RadioDesign, rows: list[dict[str, Any]]) -> tuple[list[Component], list[dict]]:
    comps = adjust(components(d, rows), plan.ALPHA)
    over = {c.finding: plan.finding(c.finding).over for c in comps}
    return comps, finding_rows(comps, over)


def verdict_grid(findings: list[dict[str, Any]], bodies=BODIES) -> list[dict[str, Any]]:
    """One row per finding, one column per arm: its verdict against the reference."""
    by = {f["finding"]: f["verdict"] for f in findings}
    rows = []
    for key in FINDINGS:
        row: dict[str, Any] = {"finding": key}
        for arm in arms(bodies)[1:]:
            row[arm_label(arm)] = by.get(f"{key} [{arm_label(arm)}]", "")
        rows.append(row)
    return rows


def means(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean per configuration of the runs that completed (and how many did)."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        key = (r["body"], r["radio"], r["meeting"], r["strategy"], r["robots"])
        groups.setdefault(key, []).append(r)
    out = []
    for (body, radio, meeting, strategy, n), rs in sorted(groups.items()):
        done = [r for r in rs if r["status"] == effects.OK and r["completed"] is True]
        row: dict[str, Any] = {
            "body": body,
            "radio": radio,
            "meeting": meeting if strategy == "rendezvous" else "",
            "strategy": strategy,
            "robots": n,
            "completed": f"{len(done)}/{len(rs)}",
        }
        for m in ("moves_per_cell", "steps", "mean_unique", "requests", "exchanges"):
            vals = [float(r[m]) for r in done if r[m] not in ("", None)]
            row[m] = round(float(np.mean(vals)), 3) if vals else math.nan
        row["aborted_meetings"] = round(
            float(np.mean([float(r["aborted_meetings"] or 0) for r in done])) if done else 0.0, 2
        )
        out.append(row)
    return out


def _table(title: str, rows: list[dict[str, Any]]) -> str:
    """``rows`` (dicts with the same keys) under ``title``, by report.validation's table."""
    if not rows:
        return f"{title}\n\n(no rows)\n"
    cols = list(rows[0])
    return report.markdown_table(title, cols, [[_cell(r[c]) for c in cols] for r in rows])


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:g}"
    return str(v)


def f4_table(comps: list[Component]) -> list[dict[str, Any]]:
    """F4 per robot count and arm: the arm's relative effect (base - rendezvous mean unique
    data over base) with its 95 % interval, and its verdict against the reference."""
    rows = []
    for c in comps:
        if not c.finding.startswith("F4"):
            continue
        rows.append(
            {
                "arm": c.labels[1],
                "component": c.component,
                "n": c.n,
                "reference relative effect": _ci(*_rel(c.grid)),
                "arm relative effect": _ci(*_rel(c.physics)),
                "verdict": c.verdict,
            }
        )
    return rows


def _rel(side) -> tuple[float, float, float]:
    return side.relative, side.rel_low, side.rel_high


def _ci(m: float, lo: float, hi: float) -> str:
    if not math.isfinite(m):
        return "-"
    return f"{m:+.2f} [{lo:+.2f}, {hi:+.2f}]" if math.isfinite(lo) else f"{m:+.2f}"


def figure(
    comps: list[Component],
    path: Path,
    bodies=BODIES,
    labels: list[str] | None = None,
    reference: str = "grid, paper radio",
) -> None:
    """Per finding (a panel): every arm's relative effect per component with its 95 %
    interval, the reference's as a band, the equivalence margin dotted; ``labels``: the arms
    (default: the F4 question's on ``bodies``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = labels or [arm_label(a) for a in arms(bodies)[1:]]
    fig, axes = plt.subplots(len(FINDINGS), 1, figsize=(11, 3.1 * len(FINDINGS)), sharex=True)
    colours = {"holds": "tab:green", "holds in direction": "tab:cyan", "weakens": "tab:olive"}
    colours |= {"vanishes": "tab:purple"}
    colours |= {"reverses": "tab:red", "inconclusive": "tab:gray"}
    for ax, key in zip(axes, FINDINGS, strict=True):
        mine = [c for c in comps if c.finding.startswith(key + " ")]
        names = sorted({c.component for c in mine})
        width = 0.8 / max(1, len(names))
        for j, name in enumerate(names):
            for c in (c for c in mine if c.component == name):
                x = labels.index(c.labels[1]) + (j - (len(names) - 1) / 2) * width
                m, lo, hi = c.physics.relative, c.physics.rel_low, c.physics.rel_high
                if math.isfinite(m):
                    err = [[m - lo], [hi - m]] if math.isfinite(lo) else None
                    ax.errorbar(x, m, yerr=err, fmt="o", ms=4, color=colours[c.verdict], capsize=2)
            ref = next((c for c in mine if c.component == name), None)
            if ref is not None and math.isfinite(ref.grid.relative):
                shade = 0.3 + 0.6 * j / max(1, len(names) - 1)  # one grey per component
                ax.axhline(ref.grid.relative, color="k", lw=0.6, ls="-", alpha=shade)
        ax.axhline(0.0, color="k", lw=0.8)
        for s in (-plan.MARGIN, plan.MARGIN):
            ax.axhline(s, color="k", lw=0.6, ls=":")
        ax.set_ylabel(f"{key} relative effect")
        ax.set_title(
            f"{key}: {plan.finding(key).claim}\npoints: each arm's {', '.join(names)} (left to "
            f"right); grey lines: the reference's ({reference})",
            fontsize=8,
        )
    axes[-1].set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=8)
    handles = [
        plt.Line2D([], [], marker="o", ls="", color=col, label=v) for v, col in colours.items()
    ]
    fig.legend(handles=handles, fontsize=7, ncol=5, loc="lower center")
    fig.tight_layout(rect=(0, 0.03, 1, 1))  # room for the legend under the arm labels
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------- the whole study
def docs_block(quick: bool, bodies: tuple[str, ...] = BODIES) -> str:
    """The name of the generated block of docs/studies/radio.md the study's outputs fill."""
    only = "" if tuple(bodies) == BODIES else f" --body {','.join(bodies)}"
    return f"marsbullet reproduce radio{' --quick' if quick else ''}{only} --docs"


def reproduce(
    out: Path,
    quick: bool = False,
    workers: int = 2,
    backend: str = "local",
    scheduler: str | None = None,
    docs: str | Path | None = None,
    bodies: tuple[str, ...] = BODIES,
    report_only: bool = False,
    parts: tuple[str, ...] | None = None,
) -> list[str]:
    """Run (or resume) the study's ``parts`` (:func:`parts_of`) and write their tables and
    figures to ``out``; ``docs``: also rewrite each block of that page the parts fill
    (:func:`docs_block`, :func:`scale_docs_block`); ``report_only``: run nothing (a folder
    without stores: re-stated from its committed runs tables)."""
    out.mkdir(parents=True, exist_ok=True)
    d = design(quick, out, bodies)
    files: list[str] = []
    blocks: dict[str, Path] = {}
    for part in parts_of(quick, parts):
        if part == "f4":
            files += _run_part(out, d, "radio", sweep_text(d), report_only, workers, backend,
                               scheduler)  # fmt: skip
            blocks[docs_block(quick, bodies)] = out / "docs_block.md"
        else:
            files += _run_part(out, d, "radio_scale", scale_sweep_text(d), report_only,
                               workers, backend, scheduler)  # fmt: skip
            blocks[scale_docs_block()] = out / f"{SCALE_PREFIX}docs_block.md"
    if docs is not None:
        from marsbullet.core.docblocks import markers, write_block

        page = Path(docs).read_text(encoding="utf-8")
        for who, source in blocks.items():
            if markers(who)[0] in page:
                write_block(docs, who, source.read_text())
    return files


def _run_part(
    out: Path,
    d: RadioDesign,
    name: str,
    text: str,
    report_only: bool,
    workers: int,
    backend: str,
    scheduler: str | None,
) -> list[str]:
    """One part: its sweep (store ``out/stores/NAME``) and its outputs."""
    from marsbullet.sweep import parse_sweep, run_sweep

    scale = name == "radio_scale"
    store = out / "stores" / name
    if report_only and not store.exists():
        return restate_scale(out, d) if scale else restate(out, d)
    t0 = time.perf_counter()
    result = run_sweep(
        parse_sweep(text, name), store, backend=backend, workers=workers, scheduler=scheduler
    )
    wall = time.perf_counter() - t0
    sys.stderr.write(result.line() + f" [{wall:.0f} s]\n")
    if scale:
        return write_scale_outputs(out, d, scale_rows(d, store), wall, store_timing(store))
    return write_outputs(out, d, run_rows(d, store), wall, store_timing(store))


def restate(out: Path, d: RadioDesign) -> list[str]:
    """The analysis of a reference folder from its committed ``runs.csv`` (no stores): the
    same outputs, the wall and CPU times of the pass that ran the runs kept from its summary."""
    import csv

    with (out / "runs.csv").open() as fh:
        rows = []
        for r in csv.DictReader(fh):
            row = effects._from_csv(r)
            row.update({k: r[k] for k in ("requests", "exchanges", "aborted_meetings", "wall_s")})
            rows.append(row)
    prev = json.loads((out / "summary.json").read_text())
    timing = {k: prev[k] for k in ("runs_cpu_s", "runs_span_s") if k in prev}
    return write_outputs(out, d, rows, prev.get("wall_s"), timing)


def store_timing(store: Path) -> dict[str, float]:
    """From the store's commits: the runs' CPU time summed, and the wall span from the first
    run's start to the last one's end (the passes that ran them, whatever later passes did)."""
    from datetime import datetime

    from marsbullet.sweep import ResultStore

    cpu, starts, ends = 0.0, [], []
    for c in ResultStore(store).commits() if store.exists() else ():
        end = datetime.fromisoformat(c["finished_at"]).timestamp()
        cpu += float(c.get("cpu_s") or 0.0)
        starts.append(end - float(c.get("elapsed_s") or 0.0))
        ends.append(end)
    span = max(ends) - min(starts) if ends else 0.0
    return {"runs_cpu_s": round(cpu, 1), "runs_span_s": round(span, 1)}


def write_outputs(
    out: Path,
    d: RadioDesign,
    rows: list[dict[str, Any]],
    wall: float | None,
    timing: dict[str, float] | None = None,
):
    try:  # the plan version the folder's runs were made under (1: before versions were kept)
        version = int(json.loads((out / "summary.json").read_text()).get("plan_version", 1))
    except (OSError, ValueError):
        version = plan.VERSION
    post_hoc = version < plan.VERSION
    comps, findings = analyse(d, rows)
    effects.write_runs(rows, out / "runs.csv", RUN_COLUMNS)
    report.write_csv([c.row() for c in comps], out / "verdicts.csv")
    report.write_csv(findings, out / "findings.csv")
    report.write_csv(verdict_grid(findings, d.bodies), out / "verdict_grid.csv")
    report.write_csv(means(rows), out / "means.csv")
    figure(comps, out / "radio_effects.png", d.bodies)
    walls = [float(r["wall_s"]) for r in rows if r["wall_s"] not in ("", None)]  # physics
    summary = {
        "design": asdict(d) | {"map": Path(d.map).name if d.quick else d.map},
        "runs": dict(Counter(r["status"] for r in rows)),
        "wall_s": None if wall is None else round(wall, 1),  # this pass's
        **(timing or {}),
        "physics_run_wall_s_median": round(float(np.median(walls)), 1) if walls else None,
        "verdicts": {f["finding"]: f["verdict"] for f in findings},
        "plan_version": version,
        "post_hoc": post_hoc,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    md = [
        f"# The radio study ({'quick' if d.quick else 'full'} design)\n",
        docs_text(d, rows, comps, findings, summary),
        components_markdown(
            comps, "Every component: reference and arm, 95 % t intervals", post_hoc=post_hoc
        ),
    ]
    (out / "radio.md").write_text("\n".join(md))
    (out / "docs_block.md").write_text(md[1])
    files = ["runs.csv", "verdicts.csv", "findings.csv", "means.csv", "radio_effects.png"]
    return [*files, "summary.json", "radio.md", "docs_block.md"]


def docs_text(
    d: RadioDesign,
    rows: list[dict[str, Any]],
    comps: list[Component],
    findings: list[dict[str, Any]],
    summary: dict[str, Any],
) -> str:
    """The block of docs/studies/radio.md (``reproduce radio --docs docs/studies/radio.md``)."""
    runs = summary["runs"]
    ok = runs.get(effects.OK, 0)
    span, cpu = summary.get("runs_span_s"), summary.get("runs_cpu_s")
    head = (
        f"Bodies: {', '.join(d.bodies)}. "
        f"{len(rows)} runs ({ok} ok{''.join(f', {v} {k}' for k, v in runs.items() if k != 'ok')}); "
        f"map `{Path(d.map).name if d.quick else d.map}`, robots {', '.join(map(str, d.robots))}, "
        f"seeds 0-{d.seeds - 1}, connectionTime {d.connection_time:g}; "
        + (
            f"the runs took {span:.0f} s of wall from the first start to the last end and "
            f"{cpu:.0f} s of CPU"
            if span
            else "run times not recorded"
        )
        + (
            f"; a physics run's median wall {summary['physics_run_wall_s_median']} s.\n"
            if summary["physics_run_wall_s_median"] is not None
            else ".\n"
        )
    )
    parts = [
        head,
        _table(
            "**Verdicts** of each finding on each arm against the paper's setting on the grid "
            "(grid, `paper` radio, the paper's meetings)"
            + (
                ", **post hoc**: these runs were made before the analysis plan's version "
                f"{plan.VERSION} that decides them"
                if summary.get("post_hoc")
                else ""
            )
            + ":",
            verdict_grid(findings, d.bodies),
        ),
        _table(
            "**F4 per robot count** (relative effect = (base - rendezvous) / base of the mean "
            "unique data at risk; > 0 is the paper's direction):",
            f4_table(comps),
        ),
        _table("**Means** of the runs that completed, per configuration:", means(rows)),
    ]
    return "\n".join(parts)


# ---------------------------------------------------------------------- the paper's scale
#: The paper's site: the canonical 100 x 100 map at 100 m cells (10 km a side), "to have a
#: realistic limitation of communication range". The grid body alone (its radio reads the
#: heights sampled at 5 m); the physics body's heightfield at that scale is not built here.
SCALE_CELL = 100.0
CANONICAL_SIDE = 100  # cells a side of the canonical rugged map the full design runs on
#: The scale part's arms (label -> run parameters), each against range only at the same scale:
#: the two link budgets at their presets' power, a UHF transmit-power sweep, and exchanges that
#: take the link's time.
SCALE_ARMS: dict[str, dict[str, Any]] = {
    "range only": RADIOS["paper"],
    "uhf 5 W": {"radio": "uhf"},
    "wifi 0.1 W": {"radio": "wifi"},
    "uhf 0.05 W": {"radio": "uhf", "radio_power": 0.05},
    "uhf 0.5 W": {"radio": "uhf", "radio_power": 0.5},
    "uhf 50 W": {"radio": "uhf", "radio_power": 50.0},
    "uhf 5 W, timed": {"radio": "uhf", "exchange": "timed"},
    "wifi 0.1 W, timed": {"radio": "wifi", "exchange": "timed"},
}
SCALE_REFERENCE = ("grid", "range only", "paper")
#: The study's two parts: the F4 question's arms (both bodies, 2 m cells) and the paper's scale.
PARTS = ("f4", "scale")
SCALE_PREFIX = "scale_"  # the scale part's files beside the F4 question's in one folder


def parts_of(quick: bool, parts: tuple[str, ...] | None) -> tuple[str, ...]:
    """The parts a run of the study makes: both in the full design, the F4 question alone in
    the quick one (its small map has no 10 km site)."""
    return ("f4",) if quick else (parts or PARTS)


def scale_arms() -> list[tuple[str, str, str]]:
    return [("grid", label, "paper") for label in SCALE_ARMS]


def scale_label(params: dict[str, Any]) -> str:
    """The scale arm a run's parameters belong to."""
    keys = {"radio": "paper", "radio_power": None, "exchange": "instant"}  # their defaults
    for label, arm in SCALE_ARMS.items():
        if all(params.get(k, v) == arm.get(k, v) for k, v in keys.items()):
            return label
    raise KeyError(f"no scale arm for {params}")


def scale_sweep_text(d: RadioDesign) -> str:
    text = (
        'name = "radio_scale"\ncommand = "explore"\n'
        f"seeds = {d.seeds}\ntimeout = {d.timeout}\n\n[fixed]\n"
        f'body = "grid"\nmap = {json.dumps(d.map)}\nconnection_time = {d.connection_time}\n'
        f"cell_size = {SCALE_CELL}\n\n[grid]\nrobots = {json.dumps(list(d.robots))}\n"
    )
    for arm in SCALE_ARMS.values():
        for strategy in ("base", "rendezvous"):
            case = {**arm, "strategy": strategy}
            text += "\n[[cases]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in case.items())
    return text


def _scale_tasks(d: RadioDesign):
    from marsbullet.sweep import parse_sweep

    return parse_sweep(scale_sweep_text(d), "radio_scale").tasks


def scale_rows(d: RadioDesign, store: Path) -> list[dict[str, Any]]:
    """Every run of the scale part as a row (the arm's label in ``radio``), with the link
    time of timed exchanges."""
    from marsbullet.sweep import ResultStore

    commits = {c["key"]: c for c in ResultStore(store).commits()} if store.exists() else {}
    rows = []
    for t in _scale_tasks(d):
        c = commits.get(t.key)
        status = effects.NOT_RUN if c is None else str(c["status"])
        rec = c and c["record"]
        row = effects.run_row("exploration", t.params, t.seed, status, rec, {})
        row.update(sweep="radio", radio=scale_label(t.params), meeting="paper")
        row["exchange_s"] = ((rec or {}).get("transfers") or {}).get("exchange_seconds", "")
        rows.append(row)
    return rows


SCALE_COLUMNS = (*RUN_COLUMNS, "exchange_s")


def scale_components(d: RadioDesign, rows: list[dict[str, Any]]) -> list[Component]:
    """F1-F4 on every scale arm against range only at the same scale (raw p-values)."""
    idx = {effects._key(r): r for r in rows}
    seeds = list(range(d.seeds))
    out = []
    for key in FINDINGS:
        f = plan.finding(key)
        for arm in scale_arms()[1:]:
            g = replace(f, sweep="radio", sides=(SCALE_REFERENCE[1], arm[1]))
            parts = ["base", "rendezvous"] if key == "F2" else list(d.robots)
            prefix = "strategy" if key == "F2" else "robots"
            for part in parts:
                sides = [
                    _sides(key, SCALE_REFERENCE, part, d.robots),
                    _sides(key, arm, part, d.robots),
                ]
                name = f"{prefix}={part}"
                out.append(
                    effects.paired_component(g, f"{key} [{arm[1]}]", name, sides, idx, seeds)
                )
    return out


def scale_analyse(d: RadioDesign, rows: list[dict[str, Any]]):
    comps = adjust(scale_components(d, rows), plan.ALPHA)
    over = {c.finding: plan.finding(c.finding).over for c in comps}
    return comps, finding_rows(comps, over)


_SAME = ("completed", "steps", "requests", "exchanges", "mean_unique", "moves_per_cell")


def _same_run(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Two runs' records agree on every metric the study reads (floats to 1e-9)."""
    for k in _SAME:
        x, y = a.get(k), b.get(k)
        try:
            if not math.isclose(float(x), float(y), rel_tol=1e-9, abs_tol=1e-9):
                return False
        except (TypeError, ValueError):
            if str(x) != str(y):
                return False
    return True


def identical_to_range_only(
    rows: list[dict[str, Any]], reference: str, arm: str
) -> tuple[int, int]:
    """(runs of ``arm`` that are the ``reference`` arm's run of the same configuration and
    seed, runs compared): the rows' ``radio`` names the arm."""

    def key(r):
        return (r["strategy"], int(r["robots"]), int(r["seed"]))

    ref = {key(r): r for r in rows if r["radio"] == reference and r["status"] == effects.OK}
    mine = [r for r in rows if r["radio"] == arm and r["status"] == effects.OK and key(r) in ref]
    return sum(_same_run(r, ref[key(r)]) for r in mine), len(mine)


def scale_verdict_rows(
    rows: list[dict[str, Any]], findings: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """One row per scale arm: how many of its runs are the range-only run, and each
    finding's verdict against range only."""
    by = {f["finding"]: f["verdict"] for f in findings}
    out = []
    for arm in scale_arms()[1:]:
        same, n = identical_to_range_only(rows, SCALE_REFERENCE[1], arm[1])
        row: dict[str, Any] = {"arm": arm[1], "runs identical to range only": f"{same}/{n}"}
        for key in FINDINGS:
            row[key] = by.get(f"{key} [{arm[1]}]", "")
        out.append(row)
    return out


def _f4_by_robots(comps: list[Component]) -> list[dict[str, Any]]:
    """F4's relative effect per arm (rows) and robot count (columns), the verdict beside."""
    f4 = [c for c in comps if c.finding.startswith("F4")]
    robots = sorted({c.component for c in f4}, key=lambda s: int(s.split("=")[1]))
    rows = [
        {"arm": SCALE_REFERENCE[1]}
        | {
            r.split("=")[1] + " robots": _ci(*_rel(next(c for c in f4 if c.component == r).grid))
            for r in robots
        }
    ]
    for arm in scale_arms()[1:]:
        row: dict[str, Any] = {"arm": arm[1]}
        for r in robots:
            c = next(c for c in f4 if c.component == r and c.labels[1] == arm[1])
            row[r.split("=")[1] + " robots"] = f"{_ci(*_rel(c.physics))}: {c.verdict}"
        rows.append(row)
    return rows


def _holds(verdict: str) -> bool:
    return verdict in ("holds", "holds in direction")


def scale_statement(
    d: RadioDesign,
    rows: list[dict[str, Any]],
    comps: list[Component],
    small_rows: list[dict[str, Any]] | None,
) -> str:
    """Which of the 200 m site's results hold only for range-only links there, from the
    runs: ``small_rows`` are the F4 question's grid runs (2 m cells) of the same folder."""
    budget = [a[1] for a in scale_arms()[1:]]
    lines = ["**What holds only for range-only links on the 200 m site**, from these runs:", ""]
    if small_rows:
        ref = [
            dict(r, radio="small")
            for r in small_rows
            if (r["body"], r["radio"], r["meeting"]) == REFERENCE
        ]
        big = [r for r in rows if r["radio"] == SCALE_REFERENCE[1]]
        same, n = identical_to_range_only(ref + big, "small", SCALE_REFERENCE[1])
        uhf_small = [
            dict(r, radio="small uhf")
            for r in small_rows
            if (r["body"], r["radio"], r["meeting"]) == ("grid", "uhf", "paper")
        ]
        s_same, s_n = identical_to_range_only(ref + uhf_small, "small", "small uhf")
        b_same, b_n = identical_to_range_only(rows, SCALE_REFERENCE[1], "uhf 5 W")
        per = {
            st: identical_to_range_only(
                [r for r in rows if r["strategy"] == st], SCALE_REFERENCE[1], "uhf 5 W"
            )
            for st in ("base", "rendezvous")
        }
        lines.append(
            f"- **Range-only links do not see the scale**: {same} of {n} range-only runs at "
            f"{SCALE_CELL:g} m cells are the 2 m-cell run of the same seed (the protocol's "
            "ranges are in cells): the reference here is the 200 m site's."
        )
        where = "only on the 200 m site" if b_same < b_n else "at both scales"
        lines.append(
            f"- **`uhf` is the paper's radio {where}**: there {s_same} of {s_n} `uhf` runs "
            f"are the range-only run; at {SCALE_CELL:g} m cells {b_same} of {b_n} are "
            f"(base station {per['base'][0]} of {per['base'][1]}, rendezvous "
            f"{per['rendezvous'][0]} of {per['rendezvous'][1]})."
        )
    ratios = _link_ratios(rows, budget)
    if ratios:
        (rq_lo, rq_hi), (ex_lo, ex_hi) = ratios
        lines.append(
            f"- **What the link does**: under the link budgets the rendezvous runs make "
            f"{rq_lo:.1f}-{rq_hi:.1f} times the range-only runs' requests for "
            f"{ex_lo:.2f}-{ex_hi:.2f} times their exchanges (per arm and robot count, the "
            "means below): requests the long-range link does not carry over kilometres, "
            "partners that never hear, data that stays unshared."
        )
    for key in FINDINGS:
        mine = [c for c in comps if c.finding.startswith(key + " ")]
        changed = []
        for arm in budget:
            bad = [c for c in mine if c.labels[1] == arm and not _holds(c.verdict)]
            if bad:
                parts = Counter(c.verdict for c in bad)
                comp = ", ".join(c.component.split("=")[1] for c in bad)
                changed.append(f"{arm} ({', '.join(parts)} at {comp})")
        claim = plan.finding(key).claim
        if not changed:
            words = sorted({c.verdict for c in mine if c.labels[1] in budget})
            lines.append(
                f"- **{key}** ({claim}): kept against range only under every radio here "
                f"({' or '.join(f'`{w}`' for w in words)} on every component): not a "
                "range-only result."
            )
        else:
            kept = [a for a in budget if not any(a == x.split(" (")[0] for x in changed)]
            lines.append(
                f"- **{key}** ({claim}): not kept under "
                + "; ".join(changed)
                + (f"; kept under {'; '.join(kept)}" if kept else "; kept under none")
                + ". The range-only site's verdicts for it hold only for range-only links."
            )
    weak: dict[str, list[str]] = {}
    for c in comps:
        part = c.component.split("=")[1]
        if c.grid_verdict == "inconclusive" and part not in weak.get(c.finding[:2], []):
            weak.setdefault(c.finding[:2], []).append(part)
    unshown = "; ".join(f"{k} at {', '.join(v)}" for k, v in sorted(weak.items()))
    lines += [
        "",
        '"Kept" is a verdict of `holds` or `holds in direction` on a component (per robot '
        "count; F2 per strategy) against range-only links at the same scale, by the analysis "
        "plan's rule, Holm over the part's components."
        + (
            f" Range only itself does not show {unshown} (its own verdict `inconclusive`): "
            "there an arm that does not keep the finding departs from an effect the range-only "
            "site did not establish either."
            if unshown
            else ""
        ),
    ]
    return "\n".join(lines)


def _link_ratios(
    rows: list[dict[str, Any]], arms: list[str]
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The rendezvous runs' mean requests and exchanges on ``arms`` over range only's, per
    robot count: ((lowest, highest) of the request ratios, (lowest, highest) of exchanges)."""
    m = {
        (r["radio"], r["robots"]): r
        for r in means(rows)
        if r["strategy"] == "rendezvous"
    }  # fmt: skip
    rq, ex = [], []
    for (arm, n), r in m.items():
        ref = m.get((SCALE_REFERENCE[1], n))
        if arm not in arms or ref is None or not ref["requests"] or not ref["exchanges"]:
            continue
        rq.append(r["requests"] / ref["requests"])
        ex.append(r["exchanges"] / ref["exchanges"])
    if not rq:
        return None
    return (min(rq), max(rq)), (min(ex), max(ex))


def scale_docs_text(
    d: RadioDesign,
    rows: list[dict[str, Any]],
    comps: list[Component],
    findings: list[dict[str, Any]],
    summary: dict[str, Any],
    small_rows: list[dict[str, Any]] | None = None,
) -> str:
    """The block of docs/radio.md (``reproduce radio --part scale --docs docs/radio.md``)."""
    runs = summary["runs"]
    span, cpu = summary.get("runs_span_s"), summary.get("runs_cpu_s")
    head = (
        f"Grid body, `{d.map}` map at {SCALE_CELL:g} m cells "
        f"({CANONICAL_SIDE * SCALE_CELL / 1000:g} km a side), "
        f"robots {', '.join(map(str, d.robots))}, seeds 0-{d.seeds - 1}, connectionTime "
        f"{d.connection_time:g}; {len(rows)} runs ({runs.get(effects.OK, 0)} ok"
        + "".join(f", {v} {k}" for k, v in runs.items() if k != effects.OK)
        + "); "
        + (
            f"the runs took {span:.0f} s of wall from the first start to the last end and "
            f"{cpu:.0f} s of CPU.\n"
            if span
            else "run times not recorded.\n"
        )
    )
    parts = [
        head,
        scale_statement(d, rows, comps, small_rows) + "\n",
        _table(
            "**Verdicts** of each finding on each arm against range-only links at the same "
            "scale (analysis plan version "
            f"{summary['plan_version']}, fixed before these runs):",
            scale_verdict_rows(rows, findings),
        ),
        _table(
            "**F4 per robot count**: relative effect (base - rendezvous) / base of the mean "
            "unique data at risk [95 % CI] (> 0: the paper's direction) and the verdict "
            "against range only:",
            _f4_by_robots(comps),
        ),
        _table(
            "**Means** of the runs that completed, per configuration (exchange_s: the link "
            "time of timed exchanges, s):",
            scale_means(rows),
        ),
    ]
    return "\n".join(parts)


def scale_means(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for row in means(rows):
        row = {k: v for k, v in row.items() if k not in ("body", "meeting", "aborted_meetings")}
        row["arm"] = row.pop("radio")
        done = [
            r
            for r in rows
            if r["radio"] == row["arm"]
            and r["strategy"] == row["strategy"]
            and r["robots"] == row["robots"]
            and r["status"] == effects.OK
            and r["completed"] is True
            and r["exchange_s"] not in ("", None)
        ]
        row["exchange_s"] = (
            round(float(np.mean([float(r["exchange_s"]) for r in done])), 1) if done else math.nan
        )
        out.append({"arm": row.pop("arm"), **row})
    order = {a: i for i, a in enumerate(SCALE_ARMS)}
    return sorted(out, key=lambda r: (order[r["arm"]], r["strategy"], r["robots"]))


def write_scale_outputs(
    out: Path,
    d: RadioDesign,
    rows: list[dict[str, Any]],
    wall: float | None,
    timing: dict[str, float] | None = None,
) -> list[str]:
    """The scale part's files (``scale_*``) beside the F4 question's in ``out``."""
    p = SCALE_PREFIX
    try:
        prev = json.loads((out / f"{p}summary.json").read_text())
        version = int(prev.get("plan_version", plan.VERSION))
    except (OSError, ValueError):
        version = plan.VERSION
    comps, findings = scale_analyse(d, rows)
    small = _small_rows(out)
    effects.write_runs(rows, out / f"{p}runs.csv", SCALE_COLUMNS)
    report.write_csv([c.row() for c in comps], out / f"{p}verdicts.csv")
    report.write_csv(findings, out / f"{p}findings.csv")
    report.write_csv(scale_means(rows), out / f"{p}means.csv")
    labels = [a[1] for a in scale_arms()[1:]]
    figure(comps, out / f"{p}effects.png", labels=labels, reference=SCALE_REFERENCE[1])
    summary = {
        "design": asdict(d) | {"bodies": ["grid"], "cell_size": SCALE_CELL},
        "arms": SCALE_ARMS,
        "runs": dict(Counter(r["status"] for r in rows)),
        "wall_s": None if wall is None else round(wall, 1),
        **(timing or {}),
        "verdicts": {f["finding"]: f["verdict"] for f in findings},
        "plan_version": version,
        "post_hoc": version < plan.VERSION,
    }
    (out / f"{p}summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    text = scale_docs_text(d, rows, comps, findings, summary, small)
    md = [
        "# The radio study at the paper's scale (grid, 100 m cells)\n",
        text,
        components_markdown(comps, "Every component: range only and arm, 95 % t intervals"),
    ]
    (out / f"{p}radio.md").write_text("\n".join(md))
    (out / f"{p}docs_block.md").write_text(text)
    names = ("runs.csv", "verdicts.csv", "findings.csv", "means.csv", "effects.png")
    return [p + n for n in (*names, "summary.json", "radio.md", "docs_block.md")]


def _read_runs(path: Path) -> list[dict[str, Any]]:
    import csv

    with path.open() as fh:
        rows = []
        for r in csv.DictReader(fh):
            row = effects._from_csv(r)
            row.update({k: r[k] for k in ("requests", "exchanges", "aborted_meetings", "wall_s")})
            if "exchange_s" in r:
                row["exchange_s"] = r["exchange_s"]
            rows.append(row)
    return rows


def _small_rows(out: Path) -> list[dict[str, Any]] | None:
    """The F4 question's runs of the same folder (2 m cells), if it holds them."""
    path = out / "runs.csv"
    return _read_runs(path) if path.is_file() else None


def restate_scale(out: Path, d: RadioDesign) -> list[str]:
    """The scale part's analysis from its committed ``scale_runs.csv`` (no store)."""
    rows = _read_runs(out / f"{SCALE_PREFIX}runs.csv")
    prev = json.loads((out / f"{SCALE_PREFIX}summary.json").read_text())
    timing = {k: prev[k] for k in ("runs_cpu_s", "runs_span_s") if k in prev}
    return write_scale_outputs(out, d, rows, prev.get("wall_s"), timing)


def scale_docs_block() -> str:
    """The name of the generated block (docs/radio.md) the scale part's outputs fill."""
    return "marsbullet reproduce radio --part scale --docs"
