"""A run's own peak memory, in a process that may have run others before it (a sweep worker
is reused for many runs, and ``ru_maxrss`` is the process's peak over all of them)."""

from __future__ import annotations

import resource
from pathlib import Path

_CLEAR_REFS = Path("/proc/self/clear_refs")
_STATUS = Path("/proc/self/status")


def reset_peak() -> bool:
    """Start a new peak-memory window (Linux: "5" in clear_refs resets VmHWM to the current
    resident size, and touches nothing else). False where the platform cannot: :func:`peak_mb`
    then reports the process's lifetime peak."""
    try:
        _CLEAR_REFS.write_text("5")
    except OSError:
        return False
    return True


def peak_mb() -> float:
    """Peak resident memory [MB] since the last :func:`reset_peak` (VmHWM), or the process's
    lifetime peak (``ru_maxrss``) where /proc is not there."""
    try:
        for line in _STATUS.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024  # kB
    except (OSError, ValueError, IndexError):
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: kB
