"""Fault schedules for exploration runs: robot losses, link dropouts, bursty channels,
base-station outages and stalled motors, the same on every body.

* :mod:`marsbullet.faults.spec` — the spec grammar (``lose:1@300``, ``dropout:0.1``, ...) and
  its validation (errors name ``faults``; the CLI shows them as ``--fault``);
* :mod:`marsbullet.faults.hooks` — :class:`FaultHook`, the episode hook that applies a schedule
  through ``episode.lose``, the body's ``stall`` and a link wrapper installed at ``on_start``.

See docs/faults.md.
"""

from marsbullet.faults.spec import FaultSpec, parse_fault, parse_faults

__all__ = ["FaultSpec", "parse_fault", "parse_faults"]
