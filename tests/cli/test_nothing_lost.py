"""Fault tests: no command loses what it computed or what the user had.

The installed package is read-only data; a cost table that cannot price every level is never
written; outputs are checked against each other and against the inputs before the run; a failure
after the work is exit status 3 (partial), not 2.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from marsbullet.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "assets" / "terrain" / "hazard_costs.json"


def _exit(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def _table(never_crossed: int | None = None) -> dict:
    table = json.loads(SHIPPED.read_text())
    if never_crossed is not None:
        row = table["levels"][str(never_crossed)]
        row.update(crossed=0, success_rate=0.0, mean_speed=0.0)
    return table


@pytest.fixture
def fake_trials(monkeypatch):
    """``calibrate`` without the trials: the table they would give, chosen by the test."""
    from marsbullet.bodies.physics import traversability

    made = {}

    def fake(lanes, progress=None):
        made["lanes"] = lanes
        made.get("during", lambda: None)()  # what happens to the machine while trials run
        return made["table"]

    monkeypatch.setattr(traversability, "calibrate", fake)
    return made


def test_calibrate_writes_a_user_path_by_default_never_the_package(
    fake_trials, tmp_path, monkeypatch, capfd
):
    from marsbullet.cli.calibrate import DEFAULT_OUT

    shipped = SHIPPED.read_bytes()
    fake_trials["table"] = _table()
    monkeypatch.chdir(tmp_path)
    assert main(["calibrate", "--lanes", "2"]) == 0
    assert not DEFAULT_OUT.is_absolute()
    assert json.loads((tmp_path / DEFAULT_OUT).read_text())["levels"]["4"]["crossed"] == 10
    assert SHIPPED.read_bytes() == shipped
    capfd.readouterr()


def test_a_table_that_cannot_price_every_level_is_printed_not_written(fake_trials, tmp_path, capfd):
    out = tmp_path / "costs.json"
    out.write_text('{"mine": true}\n')
    fake_trials["table"] = _table(never_crossed=4)
    capfd.readouterr()
    assert main(["calibrate", "--lanes", "1", "--out", str(out)]) == 3
    captured = capfd.readouterr()
    assert out.read_text() == '{"mine": true}\n'  # the old table kept
    assert "level 4 was never crossed" in captured.err and "not written" in captured.err
    assert "Traceback" not in captured.err
    assert captured.out.startswith("level  crossed")  # the measurement is still shown


def test_calibrate_docs_failing_after_the_trials_is_partial(fake_trials, tmp_path, capfd):
    from marsbullet.bodies.physics.traversability import DOCS_WHO
    from marsbullet.core.docblocks import markers

    page = tmp_path / "physics.md"
    begin, end = markers(DOCS_WHO)
    page.write_text(f"# page\n{begin}\nold\n{end}\n")
    fake_trials["table"] = _table()
    fake_trials["during"] = page.unlink  # the page vanishes while the trials run
    out = tmp_path / "t.json"
    assert main(["calibrate", "--out", str(out), "--docs", str(page)]) == 3
    err = capfd.readouterr().err
    assert out.is_file() and "--docs" in err and "Traceback" not in err


def test_a_read_only_docs_page_is_refused_before_the_trials(fake_trials, tmp_path, capfd):
    from marsbullet.bodies.physics.traversability import DOCS_WHO
    from marsbullet.core.docblocks import markers

    page = tmp_path / "physics.md"
    begin, end = markers(DOCS_WHO)
    page.write_text(f"{begin}\nold\n{end}\n")
    page.chmod(0o444)
    fake_trials["table"] = _table()
    try:
        status = _exit(["calibrate", "--out", str(tmp_path / "t.json"), "--docs", str(page)])
    finally:
        page.chmod(0o644)
    assert status == 2 and "lanes" not in fake_trials  # no trial ran
    assert "--docs" in capfd.readouterr().err


def test_docs_blocks_are_written_atomically(tmp_path, monkeypatch):
    from marsbullet.core import paths
    from marsbullet.core.docblocks import markers, write_block

    page = tmp_path / "p.md"
    begin, end = markers("x")
    page.write_text(f"head\n{begin}\nold\n{end}\ntail\n")
    page.chmod(0o640)

    def broken(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(paths.os, "replace", broken)
    with pytest.raises(OSError):
        write_block(page, "x", "new")
    assert page.read_text() == f"head\n{begin}\nold\n{end}\ntail\n"  # the old page, whole
    assert not list(tmp_path.glob(".*.tmp-*"))
    monkeypatch.undo()
    write_block(page, "x", "new")
    assert page.read_text() == f"head\n{begin}\nnew\n{end}\ntail\n"
    assert page.stat().st_mode & 0o777 == 0o640


def test_no_writer_writes_inside_the_package(tmp_path):
    from marsbullet.core.errors import InputError
    from marsbullet.core.paths import atomic_write, outside_package

    pkg = Path(__import__("marsbullet").__file__).resolve().parent
    with pytest.raises(InputError, match="inside the installed marsbullet package"):
        atomic_write(pkg / "terrain" / "x.json", b"{}")
    assert not (pkg / "terrain" / "x.json").exists()
    assert outside_package(tmp_path / "x", "--out") == tmp_path / "x"


@pytest.mark.parametrize("huge", [1e9, 1e300])
def test_a_huge_range_costs_no_more_than_the_whole_map(huge):
    # every pair of cells of a 16 x 16 map is within 32 cells: a larger range is the same run
    import time

    from marsbullet.missions import exploration

    base = {"map": "random", "size": (16, 16), "robots": 3, "meeting": "link", "radio": "uhf"}
    t0 = time.process_time()
    huge_run = exploration.run(exploration.Params(**base, short_range=huge), 1)
    assert time.process_time() - t0 < 10.0
    whole_map = exploration.run(exploration.Params(**base, short_range=32.0), 1)
    for record in (huge_run, whole_map):
        record.pop("params")
        record.pop("timing", None)
    assert huge_run == whole_map


@pytest.mark.parametrize(
    "folder, study",
    [("radio/reference_quick", "radio"), ("radio/reference_grid", "radio"),
     ("validation/reference_quick", "validation")],
)  # fmt: skip
def test_the_docs_regenerate_commands_accept_copies_of_their_folders(folder, study, tmp_path):
    # docs/radio.md and docs/validation.md regenerate their blocks with `--out` at these folders
    import shutil

    from marsbullet.cli.reproduce import claim_out

    copy = tmp_path / "copy"
    shutil.copytree(ROOT / "experiments" / folder, copy)
    assert claim_out(copy, study) == copy


@pytest.fixture(scope="module")
def small_store(tmp_path_factory) -> tuple[Path, str]:
    from marsbullet.sweep import load_sweep

    d = tmp_path_factory.mktemp("store")
    (d / "ok.toml").write_text('command = "explore"\n[fixed]\nmap = "random"\nsize = [12, 12]\n')
    argv = ["sweep", str(d / "ok.toml"), "--out", str(d / "store"), "--workers", "0"]
    assert main([*argv, "--keep-traces"]) == 0
    return d / "store", load_sweep(d / "ok.toml").tasks[0].key


def test_report_html_leaves_out_a_trace_of_no_run(small_store, tmp_path, capfd):
    import shutil

    store, key = small_store
    copy = tmp_path / "store"
    shutil.copytree(store, copy)
    shutil.copy(copy / "traces" / f"{key}.npz", copy / "traces" / f"{'0' * len(key)}.npz")
    capfd.readouterr()
    assert main(["report", str(copy), "--html", "--out", str(tmp_path / "r")]) == 0
    err = capfd.readouterr().err
    assert err.count("no run of the store has this key") == 1 and "0" * len(key) in err
    page = (tmp_path / "r" / "index.html").read_text()
    assert page.count("<video") == 1 and "body None" not in page


def test_report_html_failing_after_the_tables_is_partial(small_store, tmp_path, monkeypatch, capfd):
    from marsbullet.report import html

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(html, "build_html", full)
    store, _ = small_store
    capfd.readouterr()
    assert main(["report", str(store), "--html", "--out", str(tmp_path / "r")]) == 3
    err = capfd.readouterr().err
    assert "--html: No space left on device" in err and (tmp_path / "r" / "index.md").is_file()


@pytest.mark.parametrize("command", ["exploration", "anomaly", "drive"])
def test_run_arguments_are_checked_at_the_boundary(command):
    import importlib

    from marsbullet.core.errors import InputError

    module = importlib.import_module(f"marsbullet.missions.{command}")
    with pytest.raises(InputError, match=r"^params: expected"):
        module.run(3, 0)
    with pytest.raises(InputError, match=r"^hooks: expected a sequence"):
        module.run(module.Params(), 0, hooks=None)
    with pytest.raises(InputError, match=r"^hooks: expected Hook objects, got 1"):
        module.run(module.Params(), 0, hooks=[1])
    with pytest.raises(InputError, match=r"^robots"):  # a dict goes through Params: named
        module.run({"robots": True}, 0)


def test_clean_stale_removes_only_the_files_of_dead_writers(tmp_path):
    import subprocess
    import sys

    from marsbullet.core.paths import clean_stale

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # its pid is no longer alive
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        files = {
            "mine": tmp_path / f".runs.csv.tmp-{os.getpid()}",
            "live": tmp_path / f".trace.npz.tmp-{live.pid}",
            "dead": tmp_path / f".video.mp4.tmp-{dead.pid}",
        }
        for path in files.values():
            path.write_bytes(b"half written")
        (tmp_path / "runs.csv").write_text("a finished file\n")
        assert clean_stale(tmp_path) == 1
        assert not files["dead"].exists()
        assert files["mine"].exists() and files["live"].exists()  # writers still at work
        assert (tmp_path / "runs.csv").exists()
        assert clean_stale(tmp_path, everyone=True) == 2  # a folder this process holds locked
    finally:
        live.kill()
        live.wait()
