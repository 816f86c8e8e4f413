"""A test-only run command whose runs can succeed, raise, hang or crash on chosen seeds.

Registered for a test through ``$MARSBULLET_RUN_COMMANDS`` (``fake=fake_commands``); the module
is imported by name in spawned workers and Dask workers, which inherit the test's ``sys.path``.
"""

from __future__ import annotations

import os
import signal
import time
from typing import Literal

import numpy as np

from marsbullet.core.config import StrictModel
from marsbullet.core.seeding import Streams


class Params(StrictModel):
    x: float = 1.0
    n: int = 12
    mode: Literal["ok", "raise", "hang", "hang_hard", "crash"] = "ok"
    bad_seeds: tuple[int, ...] = ()  # seeds at which ``mode`` applies (empty: every seed)
    sleep_s: float = 0.0
    flag: bool | Literal["both"] = True  # a parameter of mixed JSON types across a sweep


def run(params: Params, seed: int) -> dict:
    if params.mode != "ok" and (not params.bad_seeds or seed in params.bad_seeds):
        if params.mode == "raise":
            raise RuntimeError(f"deliberate failure at seed {seed}")
        if params.mode == "hang":
            while True:  # a Python-level hang (e.g. a controller that never converges)
                time.sleep(0.02)
        if params.mode == "hang_hard":
            # Stand-in for a hang inside C code: the soft timeout cannot reach it.
            signal.signal(signal.SIGALRM, signal.SIG_IGN)
            time.sleep(3600)
        if params.mode == "crash":
            os.kill(os.getpid(), signal.SIGKILL)
    if params.sleep_s:
        time.sleep(params.sleep_s)
    rng = Streams(seed).rng("fake")
    series = np.cumsum(rng.normal(params.x, 1.0, params.n))
    return {
        "command": "fake",
        "seed": seed,
        "params": params.model_dump(mode="json"),  # every input, as real commands record them
        "inputs": {"x": params.x, "n": params.n, "seed": seed},  # the layout of older records
        "mean": float(series.mean()),
        "final": float(series[-1]),
        "steps": params.n,
        "series": series.tolist(),
        "nested": {"half": float(series[: params.n // 2].sum()), "label": f"s{seed}"},
        "per_robot": [series[:3].tolist(), series[3:6].tolist()],
    }
