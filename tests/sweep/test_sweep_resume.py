"""``kill -9`` a sweep mid-way, resume it: every run exactly once, results as if never killed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import fake_commands
from sweep_helpers import fake_command_fixture, records, write  # noqa: F401

from marsbullet.sweep import ResultStore, load_summary, load_sweep

SWEEP = """
name = "resume"
command = "fake"
seeds = 24
[fixed]
sleep_s = 0.15
[grid]
x = [0.0, 1.0]
"""


def _alive(group: int) -> bool:
    try:
        os.killpg(group, 0)
    except ProcessLookupError:
        return False
    return True


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "marsbullet.cli.main", "sweep", *args]


def test_kill_9_mid_sweep_then_resume_runs_everything_exactly_once(tmp_path, fake_command):
    path = write(tmp_path, SWEEP)
    sweep = load_sweep(path)
    out = tmp_path / "out"
    store = ResultStore(out)
    args = (str(path), "--out", str(out), "--workers", "2", "--no-progress")
    proc = subprocess.Popen(_cli(*args), start_new_session=True, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while len(store.keys()) < 8:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "sweep made no progress"
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        # Orphaned workers notice their parent is gone and exit on their own.
        deadline = time.monotonic() + 15
        while _alive(proc.pid):
            assert time.monotonic() < deadline, "orphaned workers outlived the sweep"
            time.sleep(0.1)
    finally:
        try:  # the orphaned workers of that session, if any are still alive
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.stderr.close()
    time.sleep(0.3)  # an orphan must never write: only the parent does
    before = {c["key"]: c for c in store.commits()}
    assert 8 <= len(before) < len(sweep.tasks)
    assert len(store.manifest()) == 1  # a start line, no end line

    done = subprocess.run(_cli(*args), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{len(before)} already done" in done.stderr

    after = {c["key"]: c for c in store.commits()}
    assert sorted(after) == sorted(t.key for t in sweep.tasks)  # all there, nothing extra
    assert len(list(out.glob("runs/*/*.json"))) == len(sweep.tasks)
    assert not list(out.glob("**/.*.tmp-*"))
    for key, commit in before.items():  # finished runs were not run again
        assert after[key]["finished_at"] == commit["finished_at"]
        assert after[key]["worker"] == commit["worker"]
    for task in sweep.tasks:  # and every record is what an unkilled run gives
        expected = fake_commands.run(fake_commands.Params(**task.params), task.seed)
        assert after[task.key]["status"] == "ok"
        assert after[task.key]["record"] == json.loads(json.dumps(expected))
    starts = [e for e in store.manifest() if e["event"] == "start"]
    ends = [e for e in store.manifest() if e["event"] == "end"]
    assert len(starts) == 2 and len(ends) == 1
    assert starts[1]["todo"] == len(sweep.tasks) - len(before)
    assert ends[0]["statuses"] == {"ok": len(sweep.tasks) - len(before)}
    assert starts[0]["versions"]["pybullet"] and starts[0]["versions"]["numpy"]
    assert (out / starts[0]["sweep"]["copy"]).read_text() == SWEEP
    assert len(records(out)) == len(sweep.tasks)
    # The summary table written at the end covers the runs of both sessions, like a re-read.
    import pandas as pd

    table = pd.read_parquet(out / "summary.parquet")
    fresh = load_summary(out).sort_values(["command", "key"]).reset_index(drop=True)
    assert len(table) == len(sweep.tasks) and (table["status"] == "ok").all()
    assert table.equals(fresh[table.columns])


INTERRUPTED = """
name = "interrupted"
command = "fake"
seeds = 1
[grid]
sleep_s = [0.0, 30.0]
"""


def test_ctrl_c_of_a_process_pool_sweep_prints_one_line(tmp_path, fake_command):
    # Ctrl-C reaches the whole foreground group, workers included; only the parent may speak.
    # One worker is busy, the other idle in the pool's queue (where an interrupt once gave a
    # traceback per idle worker).
    path = write(tmp_path, INTERRUPTED)
    out = tmp_path / "out"
    store = ResultStore(out)
    args = (str(path), "--out", str(out), "--workers", "2", "--no-progress")
    proc = subprocess.Popen(
        _cli(*args),
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
        # a terminal's Ctrl-C: a suite started in the background (a non-interactive shell's
        # `&`) hands its children SIGINT ignored, and Python then keeps it ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 60
        while not out.exists() or len(store.keys()) < 1:  # the short run is done
            assert time.monotonic() < deadline and proc.poll() is None, "no progress"
            time.sleep(0.05)
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)
        err = proc.communicate(timeout=60)[1]
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1] == "interrupted", err
