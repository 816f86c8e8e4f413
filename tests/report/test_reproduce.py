"""The reproduction commands and the Table I report."""

import csv

import numpy as np
import pytest

from marsbullet.cli.main import main
from marsbullet.missions.exploration import Params, run
from marsbullet.report import exploration as report
from marsbullet.studies import exploration as study


@pytest.fixture(scope="module")
def records():
    out = []
    for strategy in ("base", "rendezvous"):
        for t in (100.0, 400.0):
            for seed in (0, 1):
                p = Params(map="rugged", strategy=strategy, robots=2, connection_time=t)
                out.append(run(p, seed))
    return out


def test_summary_rows_are_the_statistics_of_the_runs(records):
    rows = study.summary_rows(records)
    assert len(rows) == 4
    row = next(r for r in rows if r["strategy"] == "base" and r["connection_time"] == "max")
    vals = [
        r["movement_per_cell"]
        for r in records
        if r["params"]["strategy"] == "base" and r["params"]["connection_time"] == 400.0
    ]
    assert row["moves_per_cell_mean"] == pytest.approx(np.mean(vals), abs=1e-4)
    assert row["moves_per_cell_std"] == pytest.approx(np.std(vals, ddof=1), abs=1e-4)
    assert row["paper_mean"] == 0.40 and row["runs"] == 2


def test_table_i_markdown_puts_ours_next_to_the_paper(records):
    table = study.table_i_markdown(study.summary_rows(records))
    assert "vs 0.40 (0.029)" in table and "vs 0.22 (0.008)" in table  # 2-agent paper values
    assert "| gap (base) |" in table


def test_unique_data_figure_writes_png_and_csv(records, tmp_path):
    path = tmp_path / "fig.png"
    report.unique_data_figure(records, "rugged", path, study.CONNECTION_LABELS)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(path.with_suffix(".csv").open()))
    assert {r["strategy"] for r in rows} == {"base", "rendezvous"}
    assert {r["connection_time"] for r in rows} == {"min", "max"}


def test_reproduce_anomaly_writes_the_figures(tmp_path, capsys):
    assert (
        main(["reproduce", "anomaly", "--seeds", "1", "--workers", "1", "--out", str(tmp_path)])
        == 0
    )
    for name in ("figs4_5.png", "figs4_5.csv", "runs.csv", "fig3_single_run.png", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.parametrize("args", [["reproduce", "bogus"], ["reproduce", "--seeds", "0"]])
def test_reproduce_bad_input_exits_2(args, capsys):
    assert main(args) == 2
    assert "error" in capsys.readouterr().err


def test_reproduce_exploration_resumes_from_its_store(tmp_path, capsys):
    args = ["reproduce", "--seeds", "1", "--workers", "2", "--out", str(tmp_path)]
    assert main(args) == 0
    first = capsys.readouterr()
    assert "40 runs, 0 already done, 40 run now, 40 ok" in first.err
    assert "| rendezvous |" in first.out
    table = (tmp_path / "table_i.md").read_text()
    assert main(args) == 0  # nothing left to run: same tables from the store
    second = capsys.readouterr()
    assert "40 already done, 0 run now" in second.err
    assert (tmp_path / "table_i.md").read_text() == table


def test_reproduce_sweep_text_has_the_study_runs():
    from marsbullet.studies.exploration import study_specs, study_sweep_text
    from marsbullet.sweep import parse_sweep
    from marsbullet.sweep.spec import make_tasks

    sweep = parse_sweep(study_sweep_text(3))
    assert {t.key for t in sweep.tasks} == {t.key for t in make_tasks(study_specs(seeds=3))}
