"""What a physics run spent its time on: the world's cost account.

Every control period the world counts each rover once under the state it was simulated in:

* ``full:<cause>`` - driving with contacts, and why: ``rough`` ground under its footprint,
  ``near`` another body that could touch it, ``turn`` on the spot (when turns are not moved
  kinematically), ``manoeuvre`` (a supervisor's direct command: backing off, stepping aside),
  ``recovery`` (reversing along its track), ``settle`` (the hold after a hand-back), ``rock``
  (a rock could touch the belly), ``stopping`` (stopped, the wheels still ramping down),
  ``fidelity`` (fidelity "full": always);
* ``kinematic`` - driving, moved along its path without contacts;
* ``parked`` - standing (or lost) in the contact world, braked;
* ``frozen`` - standing out of the contact world (costs no solver work and no PyBullet call).

Beside the counts it keeps wall-clock seconds per bucket (``perf_counter``: cheaper to read
than the process clock; alone on a core the two agree): ``physics`` (``stepSimulation``),
``rovers`` (controllers, kinematic steps, watchdogs), ``mills``, ``transfers``, and whatever an
adapter adds (``sensing``, ``links``, ``supervisor``). ``benchmarks/bench_physics.py --cost``
prints it per run and turns it into the table of docs/physics.md.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

#: The states a rover-period is counted under, in the order tables show them.
FULL_CAUSES = (
    "rough",
    "near",
    "turn",
    "manoeuvre",
    "recovery",
    "settle",
    "rock",
    "stopping",
    "fidelity",
)
STATES = (*(f"full:{c}" for c in FULL_CAUSES), "kinematic", "parked", "frozen")


@dataclass
class CostAccount:
    periods: int = 0  # control periods stepped
    physics_periods: int = 0  # of them, periods that called stepSimulation
    physics_steps: int = 0  # stepSimulation calls
    rover_periods: Counter = field(default_factory=Counter)  # state -> rover-periods
    seconds: Counter = field(default_factory=Counter)  # bucket -> wall seconds

    def add(self, bucket: str, seconds: float) -> None:
        self.seconds[bucket] += seconds

    def as_dict(self) -> dict:
        """JSON-able: counts per state (every state present), seconds per bucket."""
        return {
            "periods": self.periods,
            "physics_periods": self.physics_periods,
            "physics_steps": self.physics_steps,
            "rover_periods": {s: int(self.rover_periods.get(s, 0)) for s in STATES},
            "seconds": {k: round(v, 4) for k, v in sorted(self.seconds.items())},
        }

    @property
    def full_periods(self) -> int:
        return sum(n for s, n in self.rover_periods.items() if s.startswith("full:"))
