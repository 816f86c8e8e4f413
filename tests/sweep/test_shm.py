"""kill -9 of a sweep's process group leaves semaphores; the next sweep removes only those."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from marsbullet.sweep.shm import PREFIX, SHM, clean_stale_semaphores

CHILD = """
import multiprocessing as mp, sys, time
from concurrent.futures import ProcessPoolExecutor
from marsbullet.sweep.shm import tag_semaphores
tag_semaphores()
pool = ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"))
pool.submit(time.sleep, 0).result()
print("ready", flush=True)
time.sleep(60)
"""


@pytest.mark.skipif(not SHM.is_dir(), reason="no /dev/shm")
def test_kill_9_leftovers_are_cleaned_and_live_ones_kept(tmp_path: Path):
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    assert proc.stdout.readline().strip() == "ready"
    mine = sorted(SHM.glob(f"sem.{PREFIX}-{proc.pid}-*"))
    assert mine, "the pool's semaphores carry the tag"
    assert clean_stale_semaphores() >= 0 and all(p.exists() for p in mine)  # alive: kept
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(0.2)
    assert all(p.exists() for p in mine), "kill -9 of the group left them behind"
    assert clean_stale_semaphores() >= len(mine)
    assert not any(p.exists() for p in mine)


def test_foreign_names_are_never_touched(tmp_path: Path):
    (tmp_path / "sem.mp-abcdef").write_bytes(b"x")
    (tmp_path / f"sem.{PREFIX}-999999999-x").write_bytes(b"x")  # no such pid: stale
    assert clean_stale_semaphores(tmp_path) == 1
    assert (tmp_path / "sem.mp-abcdef").exists()
