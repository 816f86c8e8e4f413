"""Fault-heavy runs one after another in one process keep memory flat (pytest -m slow).

The full 200-run curve is ``python benchmarks/bench_fault_soak.py``."""

from __future__ import annotations

from pathlib import Path

import pytest

from marsbullet.runs import run_by_name


def _rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
def test_fault_heavy_soak_has_bounded_memory():
    def params(i):
        faults = ["lose:any@5-80", "lose:any@30-150", "burst:0.1,0.3", "base-down:20-120"]
        return {
            "map": "random",
            "size": (40, 40),
            "robots": 3 + i % 3,
            "strategy": ("base", "rendezvous")[i % 2],
            "connection_time": 100.0,
            "faults": faults,
        }

    run_by_name("explore", params(0), 0)  # imports and JIT compilation out of the way
    start = _rss_mb()
    for i in range(1, 201):
        rec = run_by_name("explore", params(i), i)
        assert len(rec["lost_robots"]) == 2 and (rec["completed"] or rec["stall_reason"])
    assert _rss_mb() - start < 20  # measured: ~1 MB over 200 runs
