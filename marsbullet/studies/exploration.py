"""The paper's exploration study (Table I, Figs 6-7): both maps x both strategies x 1-5 robots x
min and max connectionTime x 20 seeds, on the grid body.

:func:`reproduce` is the pipeline ``marsbullet reproduce exploration`` runs: the study's runs go
through the resumable sweep store in ``out/store`` (an interrupted reproduce picks up where it
stopped, finished runs are never lost), then Table I and Figs 6-7 are drawn from the records.
"""

from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path
from typing import Any

from marsbullet.core.errors import InputError
from marsbullet.missions.exploration import CONNECTION_TIMES
from marsbullet.report import exploration as report
from marsbullet.sweep import RunSpec

MAPS = ("flat", "rugged")
STRATEGIES = ("base", "rendezvous")
ROBOTS = (1, 2, 3, 4, 5)
SEEDS = 20

# Paper Table I: moves per cell seen, mean (std) over runs.
PAPER_TABLE_I: dict[str, dict[int, tuple[float, float]]] = {
    "rendezvous": {
        1: (0.25, 0.012),
        2: (0.22, 0.008),
        3: (0.19, 0.018),
        4: (0.20, 0.020),
        5: (0.18, 0.014),
    },
    "base": {
        1: (0.67, 0.015),
        2: (0.40, 0.029),
        3: (0.36, 0.018),
        4: (0.29, 0.027),
        5: (0.27, 0.030),
    },
}
# Table I is reported for one setting; the calibrated reproduction compares it with this one.
TABLE_I_MAP = "rugged"
TABLE_I_CONNECTION = "max"


def study_specs(
    seeds: int = SEEDS,
    maps: tuple[str, ...] = MAPS,
    robots: tuple[int, ...] = ROBOTS,
    extra: dict[str, Any] | None = None,
) -> list[RunSpec]:
    """Every run of the study, in a fixed order (seed innermost)."""
    specs = []
    for map_name, strategy, n, t in itertools.product(
        maps, STRATEGIES, robots, CONNECTION_TIMES.values()
    ):
        params = {
            "map": map_name,
            "strategy": strategy,
            "robots": n,
            "connection_time": t,
            **(extra or {}),
        }
        specs.extend(RunSpec("explore", params, seed) for seed in range(seeds))
    return specs


def study_sweep_text(seeds: int = SEEDS) -> str:
    """The study as sweep-file text (TOML) for the resumable sweep runner; the same runs, with
    the same keys, as :func:`study_specs` and ``experiments/sweeps/exploration.toml``."""
    times = ", ".join(repr(t) for t in CONNECTION_TIMES.values())
    return (
        'name = "exploration"\n'
        'description = "Paper Table I / Figs 6-7 (marsbullet reproduce)"\n'
        'command = "explore"\n'
        f"seeds = {seeds}\n\n"
        "[grid]\n"
        f"map = {list(MAPS)!r}\n".replace("'", '"')
        + f"strategy = {list(STRATEGIES)!r}\n".replace("'", '"')
        + f"robots = {list(ROBOTS)!r}\n"
        + f"connection_time = [{times}]\n"
    )


#: connectionTime value -> its name in the paper ("min", "max").
CONNECTION_LABELS = {value: label for label, value in CONNECTION_TIMES.items()}


def connection_label(t: float) -> str:
    return report.connection_label(t, CONNECTION_LABELS)


def summary_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per-configuration statistics of the study's records, next to the paper's Table I."""
    return report.summary_rows(records, PAPER_TABLE_I, CONNECTION_LABELS)


def table_i_markdown(rows: list[dict[str, Any]]) -> str:
    return report.table_i_markdown(rows, PAPER_TABLE_I, TABLE_I_MAP, TABLE_I_CONNECTION)


def write_outputs(records: list[dict[str, Any]], out: Path) -> str:
    """Table I (Markdown, CSV, PNG), Figs 6-7 (PNG + CSV) and runs.jsonl; returns Table I."""
    with (out / "runs.jsonl").open("w") as fh:
        for rec in records:
            fh.write(json.dumps(rec, sort_keys=True, allow_nan=False) + "\n")
    rows = summary_rows(records)
    report.write_csv(rows, out / "table_i.csv")
    table = table_i_markdown(rows)
    (out / "table_i.md").write_text(table)
    report.table_i_figure(rows, out / "table_i.png", PAPER_TABLE_I, TABLE_I_MAP, TABLE_I_CONNECTION)
    for name, fig in (("flat", "fig6"), ("rugged", "fig7")):
        path = out / f"{fig}_unique_data_{name}.png"
        report.unique_data_figure(records, name, path, CONNECTION_LABELS)
    return table


def reproduce(out: Path, seeds: int = SEEDS, workers: int = 2) -> str:
    """Run (or resume) the study into ``out/store`` and write its outputs; returns Table I.

    Progress and warnings go to stderr; InputError if no run finished.
    """
    from marsbullet.sweep import ResultStore, parse_sweep, run_sweep

    sweep = parse_sweep(study_sweep_text(seeds), "marsbullet reproduce exploration")
    result = run_sweep(sweep, out / "store", workers=workers)
    sys.stderr.write(result.line() + "\n")
    commits = {c["key"]: c for c in ResultStore(out / "store").commits(t.key for t in sweep.tasks)}
    records = [
        commits[t.key]["record"]
        for t in sweep.tasks
        if t.key in commits and commits[t.key]["status"] == "ok"
    ]
    if len(records) < len(sweep.tasks):
        sys.stderr.write(
            f"warning: {len(sweep.tasks) - len(records)} runs failed or are missing; the tables "
            f"use the {len(records)} that finished (marsbullet report {out / 'store'})\n"
        )
    if not records:
        raise InputError("study", "no run finished")
    return write_outputs(records, out)
