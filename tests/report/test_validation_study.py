"""The validation study's sweeps parse for both designs, and the report stays simulation-free."""

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from marsbullet.studies import plan
from marsbullet.studies.validation import design, sweep_texts, terrain_rows
from marsbullet.sweep import parse_sweep


def test_full_and_quick_sweeps_parse_and_are_paired(tmp_path):
    full = {n: parse_sweep(t, n) for n, t in sweep_texts(design(False, tmp_path)).items()}
    seeds = plan.SEEDS  # the analysis plan's: 20 on every sweep
    assert (
        len(full["exploration"].tasks) == 2 * 2 * 5 * seeds["exploration"]
    )  # bodies x strategies x robots x seeds
    assert len(full["anomaly"].tasks) == 2 * 2 * 2 * 2 * seeds["anomaly"]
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
    # 2 robot counts x the seeds: both links need sight, or neither (base and rendezvous),
    # or only the data link (rendezvous: a base run never asks over the long-range link)
    k = plan.SEEDS["terrain"]
    assert len(los) == 2 * 2 * k and len(terrain) == 5 * 2 * k
    assert all(t.key in explore for t in los)
    assert not any(t.key in explore for t in terrain if t.params["radio_line_of_sight"] is not True)
    data_only = [t for t in terrain if t.params["radio_line_of_sight"] == "data"]
    assert {t.params["strategy"] for t in data_only} == {"rendezvous"}
    assert len(data_only) == 2 * k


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
    assert "verdicts.csv" in files and "completion.csv" in files and "runs.csv" in files
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["report_only"] and summary["runs_restated"] == {
        "exploration": 0, "anomaly": 0, "terrain": 0
    }  # fmt: skip
    assert not (tmp_path / "stores").exists()  # nothing was run
    # the quick maps are named relative to the output folder (a copied folder stays whole)
    assert summary["design"]["explore_map"] == "maps/rugged14_seed4.npz"
    # nothing to judge: every finding inconclusive, every run accounted for as missing
    assert set(summary["verdicts"].values()) == {"inconclusive"}
    assert "not in the committed outputs" in (tmp_path / "verdicts.csv").read_text()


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


def _row(sweep, seed, **kw):
    from marsbullet.studies.validation_effects import RUN_COLUMNS

    row = dict.fromkeys(RUN_COLUMNS, "")
    row.update(sweep=sweep, seed=seed, status="ok", completed=True, termination="completed")
    row.update(kw)
    return row


def _exploration_rows(seeds=5, stalled=(), data=None):
    """Runs of the exploration sweep: rendezvous 30 % cheaper and quicker on both bodies,
    physics 1.5x every number; ``stalled``: seeds whose lone physics base run stalled."""
    rng = np.random.default_rng(0)
    rows = []
    for s in range(seeds):
        for body, scale in (("grid", 1.0), ("physics", 1.5)):
            for n in (1, 3):
                for strategy, k in (("base", 1.0), ("rendezvous", 0.7)):
                    base = scale * k * (1.2 - 0.1 * n) * (1 + 0.01 * rng.standard_normal())
                    stall = body == "physics" and strategy == "base" and n == 1 and s in stalled
                    unique = (data or {}).get((body, strategy, n), 50.0) + rng.normal(0, 1)
                    rows.append(
                        _row(
                            "exploration", s, body=body, strategy=strategy, robots=n,
                            moves_per_cell=base, path_per_cell=1.1 * base, steps=1000 * base,
                            mean_unique=unique,
                            completed=not stall, termination="stalled" if stall else "completed",
                        )
                    )  # fmt: skip
    return rows


def _design(tmp_path, seeds=5):
    from dataclasses import replace

    from marsbullet.studies.validation import design

    return replace(design(True, tmp_path), explore_seeds=seeds, explore_robots=(1, 3))


def test_a_stalled_run_leaves_its_seed_out_on_both_sides_and_says_so(tmp_path):
    from marsbullet.report.verdicts import adjust
    from marsbullet.studies.validation_effects import completion, components

    d = _design(tmp_path)
    comps = {
        (c.finding, c.component): c for c in components(d, _exploration_rows(stalled=(2, 3, 4)))
    }
    f1 = comps[("F1", "robots=1")]
    assert (f1.n, f1.runs_used, f1.runs_design) == (2, 8, 20)
    assert f1.left_out == "physics, base, 1 robot stalled (seeds 2-4)"
    assert comps[("F1", "robots=3")].n == 5 and not comps[("F1", "robots=3")].left_out
    # physics inflates every number by 1.5: the same relative effect, a larger absolute one
    f3 = adjust(list(comps.values()), 0.05)
    f3 = next(c for c in f3 if c.finding == "F3" and c.component == "robots=3")
    assert f3.physics.effect == pytest.approx(1.5 * f3.grid.effect, rel=0.05)
    assert f3.physics.relative == pytest.approx(0.3, abs=0.02) and f3.verdict == "holds"
    rows = {
        (r["side"], r["strategy"], r["robots"]): r
        for r in completion(_exploration_rows(stalled=(2, 3, 4)))
    }
    lone = rows[("physics", "base", 1)]
    assert (lone["ran"], lone["completed"], lone["censored"]) == (5, 2, 3)
    assert (
        lone["p_low"] == pytest.approx(0.0527, abs=1e-3)
        and lone["ends"] == "2 completed, 3 stalled"
    )


def test_f1_uses_path_length_and_names_the_fallback_of_older_outputs(tmp_path):
    from marsbullet.studies.validation_effects import components

    d = _design(tmp_path)
    rows = _exploration_rows()
    for r in rows:  # the grid's path is 10 % longer than its moves here, physics' is not
        r["path_per_cell"] = r["moves_per_cell"] * (1.1 if r["body"] == "grid" else 1.0)
    f1 = {c.component: c for c in components(d, rows) if c.finding == "F1"}["robots=3"]
    assert not f1.left_out
    assert f1.grid.baseline == pytest.approx(1.1 * 0.9, rel=0.02)  # path, not moves
    older = [{**r, "path_per_cell": math.nan} for r in rows]  # a folder without the column
    f1 = {c.component: c for c in components(d, older) if c.finding == "F1"}["robots=3"]
    assert f1.left_out == "moves_per_cell in place of path_per_cell (not in these outputs)"
    assert f1.grid.baseline == pytest.approx(0.9, rel=0.02)


def test_f4_components_of_opposite_sign_are_not_averaged(tmp_path):
    from marsbullet.report.verdicts import adjust, finding_rows
    from marsbullet.studies.validation_effects import components

    d = _design(tmp_path, seeds=10)
    d = type(d)(**{**d.__dict__, "explore_robots": (1, 2, 3)})
    data = {(b, "rendezvous", 2): 20.0 for b in ("grid", "physics")}  # +30 at 2 robots
    data |= {(b, "rendezvous", 3): 80.0 for b in ("grid", "physics")}  # -30 at 3
    rows = []
    for n in (1, 2, 3):
        rows += [
            {**r, "robots": n} for r in _exploration_rows(seeds=10, data=data) if r["robots"] == 1
        ]
    rng = np.random.default_rng(5)
    for r in rows:
        r["mean_unique"] = data.get((r["body"], r["strategy"], r["robots"]), 50.0) + rng.normal(
            0, 1
        )
    comps = adjust(components(d, rows), 0.05)
    (f4,) = [f for f in finding_rows(comps, {"F4": "mean"}) if f["finding"] == "F4"]
    assert f4["verdict"] == "mixed: holds (robots 2), reverses (robots 3)"
    assert math.isnan(f4["grid_effect"])


def test_the_committed_docs_are_generated_from_the_committed_references():
    from marsbullet.report.validation import docs_drift, docs_marker

    root = Path(__file__).resolve().parents[2]
    page = root / "docs" / "studies" / "validation.md"
    text = page.read_text(encoding="utf-8")
    checked = 0
    parts = ("findings", "components", "completion", "runs", "rovers")
    for folder in sorted((root / "experiments" / "validation").iterdir()):
        if folder.is_dir() and any(docs_marker(folder.name, p) in text for p in parts):
            assert docs_drift(folder, page) == [], folder.name
            checked += 1
    assert checked >= 3  # the full, the quick and the partial reference


def test_runs_csv_alone_re_states_the_committed_quick_verdicts(tmp_path):
    import shutil

    from marsbullet.studies.validation import reproduce

    root = Path(__file__).resolve().parents[2] / "experiments" / "validation" / "reference_quick"
    copy = tmp_path / "quick"
    shutil.copytree(root, copy)
    reproduce(copy, quick=True, report_only=True)  # no stores: from runs.csv
    for name in ("verdicts.csv", "findings.csv", "completion.csv", "runs.csv"):
        # runs.csv too: re-stating a folder from its own runs.csv writes the same bytes
        assert (copy / name).read_text() == (root / name).read_text(), name


def test_a_staged_study_runs_the_first_seeds_and_adds_up_its_passes(tmp_path, monkeypatch):
    """``reproduce(seeds=N)`` runs the design's first N seeds into the same stores; each pass
    is recorded, the run wall time is their sum, and the report says it is a stage."""
    import json

    from marsbullet.studies import validation

    seen = []

    def fake_run_sweeps(d, out, *args, run=True, **kwargs):
        seen.append((d.explore_seeds, d.anomaly_seeds, d.terrain_seeds, run))
        texts = sweep_texts(d)
        assert all(f"seeds = {d.explore_seeds}\n" in t for t in texts.values())
        return {"exploration": [], "anomaly": [], "terrain": []}

    monkeypatch.setattr(validation, "run_sweeps", fake_run_sweeps)
    validation.reproduce(tmp_path, seeds=1)
    validation.reproduce(tmp_path, seeds=2)
    assert seen == [(1, 1, 1, True), (2, 2, 2, True)]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [p["seeds"] for p in summary["passes"]] == [1, 2]
    assert summary["run_wall_s"] == pytest.approx(sum(p["wall_s"] for p in summary["passes"]))
    assert summary["plan_seeds"] == {"explore": 20, "anomaly": 20, "terrain": 20}
    from marsbullet.report.validation import runs_markdown

    assert "2 of the plan's 20 seeds run so far, in 2 passes" in runs_markdown(tmp_path)
    # a report-only pass afterwards judges the runs by the stage's design and adds no pass
    validation.reproduce(tmp_path, report_only=True)
    again = json.loads((tmp_path / "summary.json").read_text())
    assert again["design"]["explore_seeds"] == 2 and len(again["passes"]) == 2


def test_a_stranded_rover_at_the_only_way_into_a_dead_end_says_how_many_cells_lie_behind():
    from marsbullet.report.validation import _cause_key
    from marsbullet.studies.validation import DeadEnds, lost_rovers

    rugged = {"body": "physics", "map": "rugged", "robots": 5}
    dead_ends = DeadEnds()
    # (92, 12), a level-4 cell, is the only drivable way into 9 cells north-west of it
    assert dead_ends.behind(rugged, 0, (92, 12)) == 9
    assert dead_ends.behind(rugged, 0, (91, 12)) == 0  # inside the dead end: nothing behind
    assert dead_ends.behind(rugged, 0, (50, 50)) == 0  # the landing site
    assert dead_ends.behind(rugged, 0, (93, 11)) == 0  # impassable: not on the drivable map
    strand = {"robot": 1, "cause": "stranded", "manoeuvre": "recovering", "hazard": 4,
              "time": 6131.0, "cell": [92, 12], "fault": "", "tilt_deg": [2.5]}  # fmt: skip
    tip = {**strand, "robot": 2, "cause": "tipped", "cell": [92, 12]}
    rec = _explore_rec("physics", "rendezvous", 5, 0, lost_rovers=[strand, tip])
    rec["params"] = rugged | {"strategy": "rendezvous"}
    rows = lost_rovers([rec])
    assert [r["dead_end_cells"] for r in rows] == [9, ""]  # counted for stranded rovers only
    assert _cause_key(rows[0]).endswith("at the only way into a dead end of 9 cells")
    assert "dead end" not in _cause_key(rows[1])
