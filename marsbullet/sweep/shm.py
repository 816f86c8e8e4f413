"""POSIX semaphores a killed sweep leaves behind in ``/dev/shm``.

A process pool's locks are named POSIX semaphores (``/dev/shm/sem.mp-*``); multiprocessing's
resource tracker unlinks them when the sweep ends — but ``kill -9`` of the whole process group
kills the tracker too, and they stay. Anonymous ``sem.mp-*`` names do not say who made them, and
unlinking a live sweep's semaphore breaks the workers it spawns later (they reopen it by name), so
a sweep only ever removes its own kind: :func:`tag_semaphores` makes this process name its
semaphores ``mp-marsbullet-<pid>-*``, and :func:`clean_stale_semaphores` removes those whose
``<pid>`` no longer exists and that this user owns. Foreign and live ones are never touched.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import re
from pathlib import Path

SHM = Path("/dev/shm")
PREFIX = "mp-marsbullet"
_NAME = re.compile(rf"^sem\.{PREFIX}-(\d+)-")


def tag_semaphores() -> None:
    """Semaphores this process creates from now on are named ``mp-marsbullet-<pid>-...``."""
    mp.current_process()._config["semprefix"] = f"/{PREFIX}-{os.getpid()}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def clean_stale_semaphores(shm: Path = SHM) -> int:
    """Unlink our tagged semaphores whose creating process is gone; how many were removed."""
    if not shm.is_dir():
        return 0
    removed = 0
    uid = os.getuid()
    for path in shm.glob(f"sem.{PREFIX}-*"):
        m = _NAME.match(path.name)
        try:
            if m is None or path.stat().st_uid != uid or _alive(int(m.group(1))):
                continue
            path.unlink()
            removed += 1
        except OSError:  # gone meanwhile, or not ours to remove
            continue
    return removed
