"""What both missions' environments share: the episode they step, bad-input errors, rendering."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from marsbullet.episode import EpisodeRun
from marsbullet.missions.prepared import PreparedRun


class ActionError(ValueError):
    """An action the environment cannot carry out; the message names the agent and action."""


def check_action(
    agent: str, action: Any, live: Sequence[str], mask: np.ndarray | None, meaning: Callable
) -> int:
    """``action`` as an int, or :class:`ActionError` naming ``agent`` and ``action``."""
    if agent not in live:
        raise ActionError(
            f"action {action!r} for agent {agent!r}, which is not in agents "
            f"(agents now: {', '.join(live) or 'none'})"
        )
    if isinstance(action, np.ndarray) and action.ndim == 0:
        action = action[()]  # a 0-d array from a policy: its one value
    if isinstance(action, bool) or not isinstance(action, numbers.Integral):
        # 4.0 or True is not an action: the same rule as every integer input (docs/learning.md)
        raise ActionError(f"action {action!r} for agent {agent!r} is not an integer")
    a = int(action)
    if mask is None or not 0 <= a < mask.size:
        n = 0 if mask is None else mask.size
        raise ActionError(f"action {action!r} for agent {agent!r} is outside 0..{n - 1}")
    if not mask[a]:
        allowed = [f"{i} ({meaning(i)})" for i in np.flatnonzero(mask)]
        raise ActionError(
            f"action {a} ({meaning(a)}) for agent {agent!r} is masked out; allowed now: "
            + ", ".join(allowed)
        )
    return a


def next_seed(seed: int | None, last: int | None) -> int:
    """The run seed of a reset: the one given; else the last one + 1; else fresh entropy."""
    if seed is not None:  # the seed rule of every entry point (CLI, sweep files, run())
        from marsbullet.core.seeding import check_seed

        return check_seed(seed, "seed")
    if last is not None:
        return last + 1
    return int(np.random.SeedSequence().entropy % (2**31))


class EpisodeDriver:
    """One prepared run and the episode loop over it, for an environment to step."""

    def __init__(self, prepared: PreparedRun, render: bool) -> None:
        self.prepared = prepared
        self.trace = None
        if render:
            from marsbullet.video.trace import TraceWriter

            self.trace = TraceWriter()
            prepared.hooks.append(self.trace)
        self.loop: EpisodeRun = prepared.loop()
        self.record: dict[str, Any] | None = None

    @property
    def episode(self) -> Any:
        return self.prepared.episode

    def step(self) -> bool:
        going = self.loop.step()
        if not going:
            self._end()
        return going

    def start(self) -> bool:
        going = self.loop.start()
        if not going:
            self._end()
        return going

    def _end(self) -> None:
        assert self.loop.outcome is not None
        self.record = self.prepared.record(self.loop.outcome)

    def frame(self, size: tuple[int, int]) -> np.ndarray:
        """The top view (H, W, 3) uint8 of the run so far (the video renderer's)."""
        from marsbullet.video.top import TopView
        from marsbullet.video.trace import Trace

        tw = self.trace
        assert tw is not None
        header = dict(tw.header)
        header.setdefault("ticks", self.loop.tick)
        header.setdefault("termination", "running")
        trace = Trace(header, tw.arrays())
        view = TopView(trace, size)
        return view.frame(float(trace["time"][-1]))

    def close(self) -> None:
        self.prepared.close()


def check_actions(actions: Any) -> Mapping[str, Any]:
    """``step``'s argument: a mapping agent -> action (ActionError otherwise)."""
    if not isinstance(actions, Mapping):
        raise ActionError(
            f"step() takes a dict of agent -> action, got {type(actions).__name__} {actions!r}"
        )
    return actions


def env_int(name: str, value: Any, lo: int = 1, hi: int | None = None) -> int:
    """An environment argument that is a whole number in lo..hi (bools are not numbers);
    ValueError naming it otherwise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        bound = f"{lo}..{hi}" if hi is not None else f">= {lo}"
        raise ValueError(f"{name} must be {bound}, got {value}")
    return int(value)


def env_float(name: str, value: Any, positive: bool = False) -> float:
    """An environment argument that is a finite number (``positive``: > 0)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value) or (positive and value <= 0):
        raise ValueError(f"{name} must be a finite{' positive' if positive else ''} number, "
                         f"got {value}")  # fmt: skip
    return float(value)


def env_hooks(hooks: Any) -> list:
    """``hooks``: a sequence of :class:`~marsbullet.episode.Hook` (ValueError otherwise)."""
    from marsbullet.episode import Hook

    if isinstance(hooks, (str, bytes)) or not isinstance(hooks, Sequence):
        raise ValueError(f"hooks must be a sequence of Hook objects, got {hooks!r}")
    for h in hooks:
        if not isinstance(h, Hook):
            raise ValueError(f"hooks must hold Hook objects, got {h!r}")
    return list(hooks)


def env_render(render_mode: Any, render_size: Any) -> tuple[Any, tuple[int, int]]:
    """``render_mode`` None or "rgb_array", ``render_size`` (W, H) in pixels, 16..4096 each."""
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
    if not (isinstance(render_size, (tuple, list)) and len(render_size) == 2):
        raise ValueError(f"render_size must be (width, height), got {render_size!r}")
    w, h = (env_int("render_size", v, 16, 4096) for v in render_size)
    return render_mode, (w, h)


def agent_names(n: int) -> list[str]:
    return [f"rover_{k}" for k in range(n)]


__all__ = [
    "ActionError",
    "EpisodeDriver",
    "agent_names",
    "check_action",
    "check_actions",
    "env_float",
    "env_hooks",
    "env_int",
    "env_render",
    "next_seed",
]


class DriverMethods:
    """What both environments do with their :class:`EpisodeDriver` (``self._driver``, None
    between episodes): the record, the loop, rendering and closing."""

    _driver: EpisodeDriver | None
    render_mode: str | None
    render_size: tuple[int, int]

    def record(self) -> dict[str, Any]:
        """The run record of the episode just ended (the run command's layout)."""
        if self._driver is None or self._driver.record is None:
            raise RuntimeError("record() before the episode ended")
        return self._driver.record

    @property
    def episode_run(self):
        """The episode loop being stepped (its ``tick``, ``outcome``)."""
        return None if self._driver is None else self._driver.loop

    def render(self) -> np.ndarray | None:
        if self.render_mode is None or self._driver is None:
            return None
        return self._driver.frame(self.render_size)

    def close(self) -> None:
        if self._driver is not None:
            self._driver.close()
            self._driver = None
