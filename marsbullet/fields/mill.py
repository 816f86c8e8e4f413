"""Field-mill measurement model: mount gain, offset, noise and range, shared by both bodies.

A reading is ``clip(gain · E_true + offset + N(0, sigma), -range, +range)``. Defaults are an
ideal sensor (the paper's readings are exact); realistic values are: noise
sigma 5–10 V/m, offset up to ±30 V/m (Boltek EFM-100, Campbell CS110), mount enhancement gain
2–3× (1–10) for a mill on a mast, range ±20 kV/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FieldMill:
    """One field mill's systematic errors plus its noise level.

    Attributes:
        sigma: white-noise standard deviation [V/m].
        offset: constant zero offset [V/m].
        gain: mount (field-enhancement) gain, dimensionless.
        range: saturation limit [V/m] (|reading| <= range); ``None`` for unlimited.
    """

    sigma: float = 0.0
    offset: float = 0.0
    gain: float = 1.0
    range: float | None = 20_000.0

    def __post_init__(self) -> None:
        if self.sigma < 0:
            raise ValueError(f"sigma must be >= 0 V/m, got {self.sigma}")
        if not self.gain > 0:
            raise ValueError(f"gain must be > 0, got {self.gain}")
        if self.range is not None and not self.range > 0:
            raise ValueError(f"range must be > 0 V/m or None, got {self.range}")

    def measure(self, true_value: np.ndarray | float, rng: np.random.Generator) -> np.ndarray:
        """Reading(s) for true field value(s) [V/m]; draws noise from ``rng`` only if sigma > 0."""
        e = self.gain * np.asarray(true_value, dtype=float) + self.offset
        if self.sigma > 0:
            e = e + rng.normal(0.0, self.sigma, size=e.shape)
        if self.range is not None:
            e = np.clip(e, -self.range, self.range)
        return e

    def measure_one(self, true_value: float, rng: np.random.Generator) -> float:
        """One reading, as :meth:`measure` gives it for a scalar (the same arithmetic and the
        same draw), without the array round trip: a mill sampled 20 times a second on each of
        several rovers calls this in the physics body's inner loop."""
        e = self.gain * float(true_value) + self.offset
        if self.sigma > 0:
            e += float(rng.normal(0.0, self.sigma))
        r = self.range
        if r is not None:
            e = min(max(e, -r), r)
        return e
