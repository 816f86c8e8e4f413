"""The risk study's sweep files, summaries and figures (synthetic records: no runs)."""

from __future__ import annotations

from pathlib import Path

from marsbullet.report import risk as report
from marsbullet.studies import risk
from marsbullet.sweep import parse_sweep


def _rec(strategy, robots, seed, steps, faults=(), lost=0, unique=(10.0, 20.0)):
    return {
        "params": {
            "strategy": strategy,
            "robots": robots,
            **({"faults": list(faults)} if faults else {}),
        },
        "seed": seed,
        "steps": steps,
        "moves": steps * robots,
        "completed": True,
        "record_every": 10,
        "mean_unique_data": list(unique),
        "series": {"max_unique_data": [0, 30]},
        "movement_per_cell": 0.3,
        "exchanges": 5,
        "dropped_links": 2 if faults else 0,
        "aborted_meetings": 0,
        "lost_unique_data": lost,
        "cells_lost": lost // 2,
        "data_total": 1000,
    }


def test_sweep_texts_parse_and_the_fault_free_runs_share_the_exploration_studys_keys():
    base = parse_sweep(risk.baseline_sweep_text(2, (1, 2)))
    assert len(base.tasks) == 2 * 2 * len(risk.DROPOUTS) * 2
    from marsbullet.studies.exploration import study_sweep_text

    paper = {t.key for t in parse_sweep(study_sweep_text(2)).tasks}
    free = [t for t in base.tasks if "faults" not in t.params]
    assert free and all(t.key in paper for t in free)
    loss = parse_sweep(risk.loss_sweep_text({("base", 2): 99, ("rendezvous", 2): 50}, 2))
    assert [t.params["faults"] for t in loss.tasks][:1] == [["lose:any@1-99"]]


def test_rows_and_figures(tmp_path: Path):
    baseline = [_rec(s, 2, seed, 100 + seed) for s in ("base", "rendezvous") for seed in (0, 1)]
    baseline += [_rec("base", 2, 0, 120, ["dropout:0.3"])]
    assert risk.loss_window(baseline) == {("base", 2): 99, ("rendezvous", 2): 99}
    loss = [
        _rec(s, 2, seed, 130, ["lose:any@1-99"], lost=40)
        for s in ("base", "rendezvous")
        for seed in (0, 1)
    ]
    rows = risk.loss_rows(baseline, loss)
    assert rows[0]["lost_unique_data"] == 40 and rows[0]["proxy_unique_at_risk"] == 15.0
    assert rows[0]["extra_steps"] == 29.5 and rows[0]["lost_pct_of_data"] == 4.0
    drops = risk.dropout_rows(baseline)
    assert {(r["strategy"], r["dropout"]) for r in drops} == {
        ("base", 0.0),
        ("base", 0.3),
        ("rendezvous", 0.0),
    }
    report.loss_figure(rows, tmp_path / "loss.png")
    report.dropout_figure(drops, tmp_path / "drop.png")
    text = report.markdown(rows, drops, 2)
    assert (tmp_path / "loss.png").stat().st_size > 0 and "| base | 2 |" in text
