"""``marsbullet report``: the numbers in the tables are the statistics of the stored runs."""

from __future__ import annotations

import fake_commands
import numpy as np
import pandas as pd
import pytest
from sweep_helpers import fake_command_fixture, write  # noqa: F401

from marsbullet.cli.main import main
from marsbullet.report.sweep import build_report, series_matrix
from marsbullet.sweep import load_sweep, run_sweep

SWEEP = """
command = "fake"
seeds = 5
[fixed]
n = 8
[grid]
x = [0.0, 2.0]
[[cases]]
mode = "ok"
[[cases]]
mode = "raise"
bad_seeds = [0, 3]
"""


@pytest.fixture
def store(tmp_path, fake_command):
    sweep = load_sweep(write(tmp_path, SWEEP))
    run_sweep(sweep, tmp_path / "out", workers=0, progress=False)
    return tmp_path / "out", sweep


def test_tables_hold_the_statistics_of_the_runs(store):
    out, _ = store
    report = build_report(out)
    table = pd.read_csv(report.out / "fake_metrics.csv")
    assert set(table["metric"]) >= {"mean", "final", "nested.half", "elapsed_s"}
    for echo in ("params.", "inputs.", "record."):  # echoes of the inputs are not metrics
        assert not any(m.startswith(echo) for m in table["metric"])
    for (mode, x), seeds in {("ok", 0.0): range(5), ("raise", 2.0): (1, 2, 4)}.items():
        finals = [fake_commands.run(fake_commands.Params(x=x, n=8), s)["final"] for s in seeds]
        row = table[(table["mode"] == mode) & (table["x"] == x) & (table["metric"] == "final")]
        assert len(row) == 1
        row = row.iloc[0]
        assert row["n"] == len(finals)
        assert row["mean"] == pytest.approx(np.mean(finals))
        assert row["std"] == pytest.approx(np.std(finals, ddof=1))
        assert row["median"] == pytest.approx(np.median(finals))
    status = pd.read_csv(report.out / "fake_status.csv")
    raised = status[status["mode"] == "raise"]
    assert raised["error"].tolist() == [2, 2] and raised["ok"].tolist() == [3, 3]
    md = (report.out / "fake.md").read_text()
    # Parameters in the order of the sweep file: [grid] first, then [[cases]].
    assert "## final" in md and "| x | mode | bad_seeds | n | mean | std | median |" in md


def test_figures_are_written_and_are_images(store):
    import matplotlib.image as mpimg

    out, _ = store
    report = build_report(out, hue="mode")
    pngs = [f for f in report.files if f.suffix == ".png"]
    names = {f.name for f in pngs}
    assert "fake_final_vs_x.png" in names and "fake_series_series.png" in names
    assert "fake_per_robot_series.png" not in names  # 2-D: stored, not drawn
    for f in pngs:
        img = mpimg.imread(f)
        assert img.shape[0] > 100 and img.shape[1] > 100
        assert img.std() > 0.01  # something is drawn


def test_series_padding():
    m = series_matrix([[1, 2, 3], [5]], "last")
    assert m.tolist() == [[1, 2, 3], [5, 5, 5]]
    m = series_matrix([[1, 2, 3], [5]], "nan")
    assert m[1, 0] == 5 and np.isnan(m[1, 1:]).all()


def test_report_cli_errors(tmp_path, store, capsys):
    out, _ = store
    assert main(["report", str(out), "--no-figures"]) == 0
    capsys.readouterr()
    for argv, needle in [
        (["report", str(tmp_path / "nope")], "results directory not found"),
        (["report", str(tmp_path)], "not a marsbullet results store"),
        (["report", str(out), "--hue", "colour"], "--hue: 'colour' is not a swept parameter"),
    ]:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1
    (tmp_path / "empty" / "runs").mkdir(parents=True)
    assert main(["report", str(tmp_path / "empty")]) == 2
    assert "no finished runs" in capsys.readouterr().err
