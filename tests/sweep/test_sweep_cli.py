"""``marsbullet sweep``: bad input exits 2 with one line naming the field, and loses nothing."""

from __future__ import annotations

import pytest
from sweep_helpers import fake_command_fixture, records, write  # noqa: F401

from marsbullet.cli.main import main

GOOD = 'command = "fake"\nseeds = 3\n[grid]\nx = [1.0, 2.0]\n'


def test_cli_runs_and_resumes(tmp_path, fake_command, capsys):
    path = write(tmp_path, GOOD)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "0"]) == 0
    err = capsys.readouterr().err
    assert "6 runs, 0 already done, 6 run now, 6 ok" in err
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    assert "6 already done" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("text", "extra", "needle"),
    [
        (None, [], "sweep file not found"),
        ("command = [", [], "not valid TOML"),
        ('command = "fake"\nseeds = 3\nworkers = 2', [], "workers: unknown key"),
        ('command = "teleport"', [], "command: unknown run command 'teleport'"),
        ('command = "fake"\n[grid]\nx = ["fast"]', [], "grid.x: "),
        ('command = "fake"\n[grid]\nxx = [1.0]', [], "grid.xx: unknown parameter"),
        (GOOD, ["--timeout", "-3"], "--timeout: must be a positive"),
        (GOOD, ["--scheduler", "tcp://127.0.0.1:1"], "--scheduler: only the dask backend"),
        (GOOD, ["--backend", "slurm"], "invalid choice"),
        (GOOD, ["--workers", "-1"], "--workers"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_keeps_results(
    tmp_path, fake_command, capsys, text, extra, needle
):
    out = tmp_path / "out"
    good = str(write(tmp_path, GOOD, "good.toml"))
    assert main(["sweep", good, "--out", str(out), "--workers", "0"]) == 0
    before = records(out)
    capsys.readouterr()
    path = tmp_path / "missing.toml" if text is None else write(tmp_path, text, "bad.toml")
    try:
        status = main(["sweep", str(path), "--out", str(out), "--workers", "0", *extra])
    except SystemExit as exc:  # argparse's own errors
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert records(out) == before


def test_unreachable_scheduler_is_an_input_error(tmp_path, fake_command, capsys):
    path = write(tmp_path, GOOD)
    argv = ["sweep", str(path), "--out", str(tmp_path / "o"), "--backend", "dask"]
    # Port 9 (discard) on loopback: nothing listens there.
    status = main([*argv, "--scheduler", "tcp://127.0.0.1:9", "--no-progress"])
    assert status == 2
    assert "--scheduler: cannot reach Dask scheduler" in capsys.readouterr().err


def test_smoke_sweep_end_to_end(tmp_path, capsys):
    from sweep_helpers import REPO

    out = tmp_path / "smoke"
    smoke = str(REPO / "experiments" / "sweeps" / "smoke.toml")
    assert main(["sweep", smoke, "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    assert "8 runs, 0 already done, 8 run now, 8 ok" in capsys.readouterr().err
    assert main(["report", str(out)]) == 0
    md = (out / "report" / "explore.md").read_text()
    assert "Swept: `strategy`, `robots`" in md and "## movement_per_cell" in md
    assert (out / "report" / "explore_movement_per_cell_vs_robots.png").stat().st_size > 10_000
    assert (out / "report" / "explore_mean_unique_data_series.png").exists()
