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


def test_constant_metrics_fold_into_one_table(store):
    """``steps`` is the fixed ``n`` in every run: one row of "same in every run", no figure and
    no per-configuration table of its own."""
    out, _ = store
    report = build_report(out)
    constants = pd.read_csv(report.out / "fake_constants.csv")
    assert constants.to_dict("records") == [{"metric": "steps", "value": 8, "runs": 16}]
    names = {f.name for f in report.files}
    assert not any(n.startswith("fake_steps_") for n in names), names
    assert "fake_final_vs_x.png" in names  # what varies keeps its figure
    md = (report.out / "fake.md").read_text()
    assert "## Same in every run" in md and "## steps\n" not in md
    assert report.details["fake"].constants == report.out / "fake_constants.csv"


def _drawn_lines(ax) -> list:
    """Line2D artists that join two or more points with a line."""
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1 and ln.get_linestyle() != "None"]


def test_a_categorical_axis_draws_runs_and_spread_not_a_line(store):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from marsbullet.report.sweep import metric_figure
    from marsbullet.sweep import load_summary

    out, _ = store
    frame = load_summary(out)
    fig = metric_figure(frame, "final", "param.mode", "param.x", [])
    ax = fig.axes[0]
    assert _drawn_lines(ax) == []  # nothing joins "ok" to "raise"
    ok = frame[frame["status"] == "ok"]
    dots = sum(len(ln.get_ydata()) for ln in ax.get_lines() if ln.get_marker() == "o")
    assert dots == len(ok)  # every run is a point
    means = [ln for ln in ax.get_lines() if ln.get_marker() == "D"]
    assert len(means) == ok.groupby(["param.mode", "param.x"]).ngroups  # mean ± std per group
    assert [t.get_text() for t in ax.get_xticklabels()] == ["ok", "raise"]
    plt.close(fig)
    # a numeric axis is still a line through the settings, ticked at each of them
    fig = metric_figure(frame, "final", "param.x", "param.mode", [])
    assert _drawn_lines(fig.axes[0])
    assert list(fig.axes[0].get_xticks()) == [0.0, 2.0]
    plt.close(fig)


def test_the_study_metrics_come_first(tmp_path, fake_command, monkeypatch, capsys):
    """The sweep file's ``metrics`` lead the figures and tables; without them the run
    command's ``REPORT_METRICS`` do; the run's cost comes last."""
    body = SWEEP.split("[fixed]", 1)[1]
    sweep = load_sweep(write(tmp_path, 'command = "fake"\nseeds = 3\n[fixed]' + body))
    run_sweep(sweep, tmp_path / "plain", workers=0, progress=False)
    monkeypatch.setattr(fake_commands, "REPORT_METRICS", ("mean",), raising=False)
    report = build_report(tmp_path / "plain")
    detail = report.details["fake"]
    assert detail.order[0] == "mean" and detail.first_from == "run command"
    assert detail.order[-1] == "elapsed_s"

    named = 'command = "fake"\nseeds = 3\nmetrics = ["series", "final", "nope"]\n[fixed]' + body
    run_sweep(load_sweep(write(tmp_path, named)), tmp_path / "named", workers=0, progress=False)
    capsys.readouterr()
    report = build_report(tmp_path / "named")
    assert "names metric 'nope', which no run records" in capsys.readouterr().err
    detail = report.details["fake"]
    assert detail.order[:2] == ["series", "final"] and detail.first_from == "sweep file"
    pngs = [f.name for f in report.files if f.suffix == ".png"]
    assert pngs[:2] == ["fake_series_series.png", "fake_final_vs_x.png"], pngs
    md = (report.out / "fake.md").read_text()
    assert md.index("## final") < md.index("## mean")


@pytest.mark.parametrize("value", ['"final"', "[1]", '["a", "a"]', '[""]'])
def test_sweep_file_metrics_must_be_names(tmp_path, fake_command, value):
    from marsbullet.core.errors import InputError

    with pytest.raises(InputError) as err:
        load_sweep(write(tmp_path, f'command = "fake"\nmetrics = {value}\n'))
    assert err.value.field == "metrics"


def test_a_series_empty_in_every_run_of_a_group_draws_no_line(tmp_path):
    from marsbullet.report.sweep import plot_series

    runs = pd.DataFrame(
        {
            "body": ["grid", "grid", "physics", "physics"],
            "strategy": ["base", "rendezvous", "base", "rendezvous"],
            "lost": [[], [], [], [3.0]],  # only one physics run has a sample
        }
    )
    path = plot_series(runs, "lost", "strategy", ["body"], "nan", tmp_path / "s.png")
    assert path == tmp_path / "s.png" and path.stat().st_size > 0
    nothing = runs.assign(lost=[[], [], [], []])
    assert plot_series(nothing, "lost", "strategy", ["body"], "nan", tmp_path / "n.png") is None
    assert not (tmp_path / "n.png").exists()


MIXED_EXPLORE = """
command = "explore"
seeds = 1
[fixed]
map = "random"
size = [16, 16]
robots = 2
connection_time = 40.0
[grid]
body = ["grid", "physics"]
strategy = ["base", "rendezvous"]
"""
MIXED_ANOMALY = """
command = "anomaly"
seeds = 1
[fixed]
steps = 30
[grid]
share = [true, false]
"""


def test_a_store_mixing_bodies_strategies_and_commands_reports(tmp_path, capfd):
    # Seed 0 of this sweep strands a physics rover in one strategy only: a list metric empty
    # in whole groups (the grid body's), which once crashed the series figures.
    store, out = tmp_path / "store", tmp_path / "report"
    for name, text in (("ex", MIXED_EXPLORE), ("an", MIXED_ANOMALY)):
        (tmp_path / f"{name}.toml").write_text(text)
        argv = ["sweep", str(tmp_path / f"{name}.toml"), "--out", str(store), "--workers", "0"]
        assert main([*argv, "--keep-traces"]) == 0
    capfd.readouterr()
    assert main(["report", str(store), "--html", "--out", str(out)]) == 0
    err = capfd.readouterr().err
    assert "Traceback" not in err
    md = (out / "explore.md").read_text()
    assert "Swept: `body`, `strategy`" in md
    status = pd.read_csv(out / "explore_status.csv")
    assert status["ok"].sum() == 4 and len(status) == 4
    assert (out / "anomaly.md").is_file() and (out / "index.html").stat().st_size > 0
    assert list(out.glob("explore_*_series.png"))
    html = (out / "index.html").read_text()
    assert "body None" not in html and html.count("<video") >= 4
