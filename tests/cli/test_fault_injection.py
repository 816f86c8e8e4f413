"""Fault injection, beside the bad-input table: kill -9 at random points of a sweep with
``--keep-traces`` and of a run with ``--video``, a disk filling up, a folder turning unusable
mid-run. Each asserts that every finished run survives (its record printed, or committed) and
that nothing half-written is left under a final name."""

from __future__ import annotations

import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from marsbullet.cli.main import main
from marsbullet.core.errors import EXIT_PARTIAL
from marsbullet.sweep import ResultStore, load_sweep
from marsbullet.video.trace import TraceWriter, load_trace

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
RUN = ["explore", "--map", "random", "--size", "12x12", "--robots", "2", "--json"]
SWEEP = """
name = "faults"
command = "explore"
seeds = 6
[fixed]
map = "random"
size = [12, 12]
[grid]
robots = [1, 2]
strategy = ["base", "rendezvous"]
"""


#: kill -9 points per test in the default suite (each costs a run; ``pytest -m slow`` adds more)
KILLS = 1


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "marsbullet.cli.main", *args]


def _finals(folder: Path) -> list[Path]:
    """Files under a final (non-temporary) name."""
    return [p for p in folder.rglob("*") if p.is_file() and not p.name.startswith(".")]


def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*.tmp-*")]


def _reference_record() -> dict:
    from marsbullet.missions import exploration

    params = exploration.Params(map="random", size=(12, 12), robots=2)
    return json.loads(json.dumps(exploration.run(params, 0)))


def _check_video(path: Path) -> None:
    import imageio_ffmpeg

    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames > 0


@pytest.mark.parametrize("kills", [KILLS, pytest.param(4, marks=pytest.mark.slow)])
def test_kill_9_during_a_video_run_leaves_no_half_file_and_the_next_run_cleans_up(tmp_path, kills):
    rng = random.Random(23 + kills)
    out = tmp_path / "out"
    video, trace = out / "run.mp4", out / "run.npz"
    args = _cli(*RUN, "--video", str(video), "--trace", str(trace))
    for _ in range(kills):  # kill -9 at random points: the run, the trace, the encoding
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
        time.sleep(rng.uniform(1.5, 6.0))  # start-up ~1 s, then ~5-10 s of encoding
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        for path in _finals(out):  # whatever carries a final name is whole
            if path == video:
                _check_video(path)
            else:
                assert path == trace
                load_trace(path)
        for path in (video, trace):
            path.unlink(missing_ok=True)
    done = subprocess.run(args, capture_output=True, text=True, env=ENV, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == _reference_record()
    assert not _temporaries(out)  # the next run removed what the kills left
    _check_video(video)
    load_trace(trace)


@pytest.mark.parametrize("kills", [KILLS, pytest.param(3, marks=pytest.mark.slow)])
def test_kill_9_of_a_sweep_keeping_traces_loses_no_finished_run(tmp_path, kills):
    rng = random.Random(2323 + kills)
    sweep_file = tmp_path / "faults.toml"
    sweep_file.write_text(SWEEP.replace("seeds = 6", f"seeds = {2 + 2 * kills}"))
    sweep = load_sweep(sweep_file)
    out = tmp_path / "store"
    store = ResultStore(out)
    args = _cli("sweep", str(sweep_file), "--out", str(out), "--workers", "2", "--keep-traces",
                "--no-progress")  # fmt: skip
    for _ in range(kills):
        target = len(store.keys()) + rng.randint(1, 5)
        proc = subprocess.Popen(args, stderr=subprocess.DEVNULL, env=ENV, start_new_session=True)
        deadline = time.monotonic() + 120
        while len(store.keys()) < target and proc.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 0.3))
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # the whole group: parent and workers
        except ProcessLookupError:
            pass  # it had finished
        proc.wait()
        time.sleep(0.2)  # let the killed workers go
        committed = {c["key"] for c in store.commits()}
        assert len(committed) == len(store.keys())  # every commit file verifies
        for key in committed:  # a committed run's trace was kept before the run was sent
            load_trace(out / "traces" / f"{key}.npz")
        for path in (out / "traces").glob("*.npz"):  # no half trace under a final name
            if not path.name.startswith("."):
                load_trace(path)
    done = subprocess.run(args, capture_output=True, text=True, env=ENV, timeout=300)
    assert done.returncode == 0, done.stderr
    assert sorted(store.keys()) == sorted(t.key for t in sweep.tasks)
    assert not _temporaries(out)
    expected = _reference_record()
    for task in sweep.tasks:
        commit = store.read_commit(task.key)
        assert commit["status"] == "ok"
        if task.params["robots"] == 2 and task.params["strategy"] == "rendezvous" and not task.seed:
            assert commit["record"] == expected  # as if never killed


def _no_space_limit() -> None:
    # A disk that fills up: files of this process may not grow past 8 KB (EFBIG, like ENOSPC;
    # the video is ~50 KB); stdout is a pipe, so the record can still be printed.
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (8_000, 8_000))


def test_a_disk_filling_up_during_the_video_keeps_the_record_and_exits_partial(tmp_path):
    video = tmp_path / "run.mp4"
    proc = subprocess.run(
        _cli(*RUN, "--video", str(video)),
        capture_output=True,
        text=True,
        env=ENV,
        preexec_fn=_no_space_limit,
        timeout=300,
    )
    assert proc.returncode == EXIT_PARTIAL, proc.stderr
    assert json.loads(proc.stdout) == _reference_record()  # the finished run is not lost
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and "--video" in errors[0] and "Traceback" not in proc.stderr
    assert not video.exists() and not _temporaries(tmp_path)


def _swap_folder_for_a_file_at(tick: int, folder: Path, monkeypatch) -> None:
    """At ``tick`` of the run, ``folder`` stops being usable: moved away and a file put in its
    place (works as root too, where a read-only folder would still be writable)."""
    original = TraceWriter.after_tick

    def after_tick(self, episode, t):
        original(self, episode, t)
        if t == tick and folder.is_dir():
            folder.rename(folder.with_name(folder.name + "-moved"))
            folder.write_text("not a folder any more\n")

    monkeypatch.setattr(TraceWriter, "after_tick", after_tick)


def test_a_folder_turning_unusable_mid_run_keeps_the_record(tmp_path, monkeypatch, capfd):
    out = tmp_path / "out"
    out.mkdir()
    _swap_folder_for_a_file_at(3, out, monkeypatch)
    argv = [*RUN, "--trace", str(out / "t.npz"), "--video", str(out / "v.mp4")]
    assert main(argv) == EXIT_PARTIAL
    captured = capfd.readouterr()
    assert json.loads(captured.out) == _reference_record()
    errors = [line for line in captured.err.splitlines() if "error:" in line]
    assert len(errors) == 2 and "--trace" in errors[0] and "--video" in errors[1]
    assert "Traceback" not in captured.err
    assert not _temporaries(tmp_path) and not list((tmp_path / "out-moved").iterdir())


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_folder_made_read_only_mid_run_keeps_the_record(tmp_path, monkeypatch, capfd):
    out = tmp_path / "out"
    out.mkdir()
    original = TraceWriter.after_tick

    def after_tick(self, episode, t):
        original(self, episode, t)
        if t == 3:
            out.chmod(0o555)

    monkeypatch.setattr(TraceWriter, "after_tick", after_tick)
    try:
        assert main([*RUN, "--video", str(out / "v.mp4")]) == EXIT_PARTIAL
    finally:
        out.chmod(0o755)
    captured = capfd.readouterr()
    assert json.loads(captured.out) == _reference_record()
    assert not list(out.iterdir())


def test_a_sweep_whose_trace_folder_turns_unusable_commits_every_run(tmp_path, monkeypatch, capfd):
    sweep_file = tmp_path / "faults.toml"
    sweep_file.write_text(SWEEP.replace("seeds = 6", "seeds = 2"))
    out = tmp_path / "store"
    traces = out / "traces"
    calls = {"n": 0}
    original = TraceWriter.on_start

    def on_start(self, episode):
        original(self, episode)
        calls["n"] += 1
        if calls["n"] == 4 and traces.is_dir():  # the fourth run: its folder is gone
            shutil.move(traces, out / "traces-moved")
            traces.write_text("not a folder any more\n")

    monkeypatch.setattr(TraceWriter, "on_start", on_start)
    argv = ["sweep", str(sweep_file), "--out", str(out), "--workers", "0", "--keep-traces"]
    assert main([*argv, "--no-progress"]) == EXIT_PARTIAL
    err = capfd.readouterr().err
    assert "5 traces not written" in err and "Traceback" not in err
    store = ResultStore(out)
    commits = list(store.commits())
    assert len(commits) == 8 and all(c["status"] == "ok" for c in commits)
    assert sum("output_error" in c for c in commits) == 5
    assert len(list((out / "traces-moved").glob("*.npz"))) == 3
    summary = (out / "summary.csv").read_text().splitlines()
    assert len(summary) == 9  # the summary was still written
