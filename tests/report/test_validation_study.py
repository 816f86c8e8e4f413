"""The validation study's sweeps parse for both designs, and the report stays simulation-free."""

import ast
from pathlib import Path

import numpy as np
import pytest

from marsbullet.studies.validation import design, sweep_texts, terrain_rows
from marsbullet.sweep import parse_sweep


def test_full_and_quick_sweeps_parse_and_are_paired(tmp_path):
    full = {n: parse_sweep(t, n) for n, t in sweep_texts(design(False, tmp_path)).items()}
    assert len(full["exploration"].tasks) == 2 * 2 * 5 * 5  # bodies x strategies x robots x seeds
    assert len(full["anomaly"].tasks) == 2 * 2 * 2 * 2 * 10
    quick = design(True, tmp_path)
    assert Path(quick.explore_map).exists() and Path(quick.anomaly_maps["flat"]).exists()
    for name, text in sweep_texts(quick).items():
        tasks = parse_sweep(text, name).tasks
        assert tasks and len({t.key for t in tasks}) == len(tasks)


def test_report_modules_do_not_import_the_simulation():
    root = Path(__file__).resolve().parents[2] / "marsbullet" / "report"
    for path in ("validation.py", "verdicts.py"):
        tree = ast.parse((root / path).read_text())
        names = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        bad = ("marsbullet.studies", "marsbullet.missions", "marsbullet.bodies")
        assert not [m for m in names if m and m.startswith(bad)], path


def test_terrain_rows_average_over_seeds():
    rec = {
        "params": {"radio_line_of_sight": True, "strategy": "base", "robots": 3},
        "exchanges": 2,
        "aborted_meetings": 0,
        "movement_per_cell": 0.5,
        "mean_unique_data": [1.0, 3.0],
        "series": {"max_unique_data": [4, 6]},
        "steps": 10,
        "completed": True,
    }
    rows = terrain_rows([rec, {**rec, "exchanges": 4}])
    assert rows[0]["exchanges"] == 3.0 and rows[0]["peak_unique"] == 6.0 and rows[0]["runs"] == 2


def test_terrain_line_of_sight_runs_are_exploration_runs_in_one_store(tmp_path):
    from marsbullet.studies.validation import STORE

    sweeps = {n: parse_sweep(t, n) for n, t in sweep_texts(design(False, tmp_path)).items()}
    explore = {t.key for t in sweeps["exploration"].tasks}
    terrain = sweeps["terrain"].tasks
    los = [t for t in terrain if t.params["radio_line_of_sight"] is True]
    assert STORE["terrain"] == "exploration"
    # 2 robot counts x 5 seeds each: both links need sight, or neither (base and rendezvous),
    # or only the data link (rendezvous: a base run never asks over the long-range link)
    assert len(los) == 2 * 2 * 5 and len(terrain) == 5 * 2 * 5
    assert all(t.key in explore for t in los)
    assert not any(t.key in explore for t in terrain if t.params["radio_line_of_sight"] is not True)
    data_only = [t for t in terrain if t.params["radio_line_of_sight"] == "data"]
    assert {t.params["strategy"] for t in data_only} == {"rendezvous"} and len(data_only) == 10


def _terrain_rec(radios, strategy, n, seed, unique):
    return {
        "params": {"radio_line_of_sight": radios, "strategy": strategy, "robots": n},
        "seed": seed,
        "completed": True,
        "exchanges": 1,
        "aborted_meetings": 0,
        "movement_per_cell": 0.5,
        "steps": 100,
        "mean_unique_data": [unique],
        "series": {"max_unique_data": [unique]},
    }


def test_t4_pairs_data_link_only_rendezvous_with_the_line_of_sight_base_runs():
    from marsbullet.studies.validation import terrain_verdicts

    # rendezvous holds less data than base when requests go by range (100 - 40 = +60), more
    # when they need line of sight (100 - 300 = -200): T4 reverses. No range-only runs: no T1-3.
    rng = np.random.default_rng(0)
    recs = []
    for s in range(6):
        for n in (3, 5):
            noise = rng.normal(0, 2, 3)
            recs += [
                _terrain_rec(True, "base", n, s, 100 + noise[0]),
                _terrain_rec(True, "rendezvous", n, s, 300 + noise[1]),
                _terrain_rec("data", "rendezvous", n, s, 40 + noise[2]),
            ]
    recs.append(_terrain_rec("data", "rendezvous", 3, 6, 40))  # seed 6 has no partners: out
    (t4,) = terrain_verdicts(recs, (3, 5))
    assert t4.finding.startswith("T4") and t4.n_seeds == 6
    assert t4.grid_effect == pytest.approx(60, abs=3) and t4.physics_effect == pytest.approx(
        -200, abs=3
    )
    assert t4.verdict == "reverses" and t4.labels == ("requests by range", "line of sight")
    rows = terrain_rows(recs)
    assert [r["radios"] for r in rows[:2]] == ["line of sight"] * 2
    assert {r["radios"] for r in rows} == {"line of sight", "line of sight, data link only"}


def _explore_rec(body, strategy, n, seed, **kw):
    return {
        "params": {"body": body, "strategy": strategy, "robots": n},
        "seed": seed,
        "termination": "completed",
        "movement_per_cell": 0.5,
        "steps": 10,
        "unreachable_cells": 0,
        **kw,
    }


def test_exploration_pairs_put_both_bodies_of_a_seed_on_one_row():
    from marsbullet.studies.validation import exploration_pairs

    recs = [
        _explore_rec("grid", "base", 3, 0),
        _explore_rec(
            "physics", "base", 3, 0, termination="stalled", stranded_robots=[1, 2],
            lost_robots=[0], unreachable_cells=4, timing={"wall_s": 9.0, "peak_rss_mb": 300.0},
        ),
        _explore_rec("grid", "base", 3, 1),  # no physics partner: left out
        _explore_rec("physics", "rendezvous", 3, 0),  # no grid partner: left out
    ]  # fmt: skip
    (row,) = exploration_pairs(recs)
    assert (row["strategy"], row["robots"], row["seed"]) == ("base", 3, 0)
    assert row["grid_termination"] == "completed" and row["physics_termination"] == "stalled"
    assert (row["stranded"], row["lost"], row["unreachable_cells"]) == (2, 1, 4)
    assert row["wall_s"] == 9.0 and row["peak_rss_mb"] == 300.0


def test_report_only_runs_nothing_and_still_writes_the_outputs(tmp_path):
    import json

    from marsbullet.studies.validation import reproduce

    files = reproduce(tmp_path, quick=True, report_only=True)
    assert "verdicts.md" in files and "exploration_pairs.csv" in files
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["report_only"] and summary["runs_ok"] == {
        "exploration": 0, "anomaly": 0, "terrain": 0
    }  # fmt: skip
    assert not (tmp_path / "stores").exists()  # nothing was run
    # the quick maps are named relative to the output folder (a copied folder stays whole)
    assert summary["design"]["explore_map"] == "maps/rugged14.npz"


def test_a_run_that_did_not_finish_counts_in_no_exploration_finding():
    import math

    from marsbullet.studies.validation import EXPLORE_METRICS

    rec = {
        "completed": True,
        "movement_per_cell": 0.5,
        "steps": 100,
        "mean_unique_data": [3.0, 5.0],
        "series": {"max_unique_data": [4, 9]},
    }
    assert [f(rec) for f in EXPLORE_METRICS.values()] == [0.5, 100.0, 4.0, 9.0]
    # the lone rover tipped over early: its figures cover only the start of the map
    assert all(math.isnan(f({**rec, "completed": False})) for f in EXPLORE_METRICS.values())


def test_committed_full_design_sweeps_are_the_generated_ones(tmp_path):
    folder = Path(__file__).resolve().parents[2] / "experiments" / "validation"
    for name, text in sweep_texts(design(False, tmp_path)).items():
        assert (folder / f"{name}.toml").read_text().endswith(text), name


def test_rover_summary_counts_losses_by_cause_lone_runs_and_the_moves_ratio():
    from marsbullet.report.validation import rovers_markdown
    from marsbullet.studies.validation import exploration_pairs, lost_rovers, rover_summary

    tip = {"robot": 1, "cause": "tipped", "manoeuvre": "recovering", "hazard": 4, "time": 9.0,
           "fault": "tipped over at 40 deg", "tilt_deg": [3.0, 12.0, 41.0]}  # fmt: skip
    fell = {**tip, "robot": 0, "cause": "fell_through_terrain", "tilt_deg": []}
    recs = [
        _explore_rec("grid", "base", 1, 0, movement_per_cell=0.5),
        _explore_rec("physics", "base", 1, 0, movement_per_cell=0.6, lost_rovers=[]),
        _explore_rec("grid", "base", 3, 0, movement_per_cell=0.2),
        _explore_rec(
            "physics", "base", 3, 0, movement_per_cell=0.3, termination="stalled",
            lost_rovers=[tip, fell],
        ),
    ]  # fmt: skip
    rows = lost_rovers(recs)
    assert [(r["robots"], r["cause"], r["peak_tilt_last_10s_deg"]) for r in rows] == [
        (3, "tipped", 41.0),
        (3, "fell_through_terrain", 0.0),
    ]
    summary = rover_summary(exploration_pairs(recs), recs)
    assert summary["rovers"] == 4 and summary["physics_runs"] == 2
    assert summary["lost_by_cause"] == {"fell_through_terrain": 1, "tipped": 1}
    assert summary["lone_base_completed"] == "1 of 1"
    assert summary["moves_ratio"] == {"median": 1.35, "min": 1.2, "max": 1.5}
    md = rovers_markdown(summary, rows)
    assert "1 fell_through_terrain, 1 tipped" in md and "recovering" in md
