"""Dust-devil electric field models: the paper's inverse-square law and an image-charge model.

Both models sum the contributions of several :class:`DustDevil` objects, each of which may move
with a constant velocity and exist only for a lifetime. Values are the vertical field E_z in
V/m at points (..., 3) in metres (z above the local ground) and time ``t`` in seconds; both
models also give the closed-form spatial gradient (V/m per metre).

Units and sign (``strength`` is interpreted by the model that sums the devil):

* :class:`PaperField` (the paper's grid world, Section III-B): E = S / r^2 with r the horizontal
  distance to the devil's axis, S in V/m·m^2 (= V·m). The paper's field is 2-D, so z is ignored.
  The law is capped near the centre at ``cap`` V/m (default 20 kV/m, the breakdown field at Mars
  pressure, Farrell et al. 2004): inside r_core = sqrt(|S|/cap) the field is flat. A negative S
  flips the sign.
* :class:`ImageChargeField` (physically grounded): a point charge Q at height H over a perfectly
  conducting ground, i.e. Q at (0, 0, H) and its image -Q at (0, 0, -H) (Zhai, Cummer & Farrell
  2006 treat the devil as a charge column; the point charge at the effective height is the lowest
  order of that). ``strength`` is E0, the signed E_z at the ground directly under the devil, in
  V/m; the ground field is E_z(r) = E0 · H^3 / (r^2 + H^2)^{3/2}: flat for r << H, ~1/r^3 beyond.
  E_z is the upward component of the field vector (SI convention, *not* the atmospheric
  "potential gradient" convention). Dust devils carry net negative charge aloft (Delory 2002), and
  a negative charge above pulls the field vector upwards, so realistic devils have E0 > 0 here.
  Defaults: E0 = 5 kV/m (Farrell 2004), H = 75 m (reported 50–100 m). The total is clipped at
  the breakdown field ``breakdown`` (|E| <= 20 kV/m).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Coulomb constant k = 1/(4 pi eps0) [N m^2 / C^2]; only used to report the charge Q.
COULOMB_K = 8.9875517923e9
#: Breakdown field near the Martian surface [V/m] (Farrell et al. 2004).
MARS_BREAKDOWN_V_PER_M = 20_000.0


@dataclass(frozen=True)
class DustDevil:
    """One dust devil.

    Attributes:
        x, y: horizontal position of the devil's axis [m] at time ``t_start``.
        strength: source strength; units set by the field model (PaperField: V·m so that
            E = S/r^2 in V/m; ImageChargeField: peak ground field E0 in V/m).
        vx, vy: constant translation velocity [m/s] (Mars: ~5 m/s, range 1–21, Greeley 2006).
        height: effective charge height H [m] (ImageChargeField only).
        t_start: time the devil forms [s].
        lifetime: how long it lasts [s]; ``math.inf`` for a permanent devil.
    """

    x: float
    y: float
    strength: float
    vx: float = 0.0
    vy: float = 0.0
    height: float = 75.0
    t_start: float = 0.0
    lifetime: float = math.inf

    def __post_init__(self) -> None:
        if not self.height > 0:
            raise ValueError(f"dust devil height must be > 0 m, got {self.height}")
        if not self.lifetime > 0:
            raise ValueError(f"dust devil lifetime must be > 0 s, got {self.lifetime}")

    def active(self, t: float) -> bool:
        """True while the devil exists: t_start <= t < t_start + lifetime."""
        return self.t_start <= t < self.t_start + self.lifetime

    def position(self, t: float) -> np.ndarray:
        """Axis position (x, y) [m] at time ``t`` (extrapolated also outside the lifetime)."""
        dt = t - self.t_start
        return np.array([self.x + self.vx * dt, self.y + self.vy * dt])


class DustDevilField:
    """Sum of per-devil contributions; subclasses define one devil's profile.

    Implements the :class:`marsbullet.fields.base.GradientField` protocol.
    """

    def __init__(self, devils: Sequence[DustDevil]) -> None:
        self.devils: tuple[DustDevil, ...] = tuple(devils)

    def active_devils(self, t: float) -> list[DustDevil]:
        return [d for d in self.devils if d.active(t)]

    def _profile(
        self, dx: np.ndarray, dy: np.ndarray, z: np.ndarray, devil: DustDevil
    ) -> tuple[np.ndarray, np.ndarray]:
        """One devil's (value, gradient (...,3)) at offsets (dx, dy) from its axis, height z."""
        raise NotImplementedError

    def _evaluate(self, points: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        p = np.asarray(points, dtype=float)
        if p.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), got {p.shape}")
        value = np.zeros(p.shape[:-1])
        grad = np.zeros(p.shape)
        for devil in self.active_devils(t):
            cx, cy = devil.position(t)
            v, g = self._profile(p[..., 0] - cx, p[..., 1] - cy, p[..., 2], devil)
            value += v
            grad += g
        return value, grad

    def _value_profile(self, dx: np.ndarray, dy: np.ndarray, z: np.ndarray, devil: DustDevil):
        """One devil's value only; subclasses may override to skip the gradient."""
        return self._profile(dx, dy, z, devil)[0]

    def value(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        """E_z [V/m] at ``points`` (..., 3) [m] and time ``t`` [s].

        The same arithmetic as :meth:`gradient`'s value, without the gradient: field mills
        sample this at 20 Hz, where the discarded gradient cost as much as the value."""
        p = np.asarray(points, dtype=float)
        if p.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), got {p.shape}")
        value = None
        for devil in self.devils:
            if not devil.active(t):
                continue
            dt = t - devil.t_start  # = DustDevil.position, without building an array
            v = self._value_profile(
                p[..., 0] - (devil.x + devil.vx * dt),
                p[..., 1] - (devil.y + devil.vy * dt),
                p[..., 2],
                devil,
            )
            value = v if value is None else value + v
        return np.zeros(p.shape[:-1]) if value is None else value

    def gradient(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Spatial gradient of E_z [V/m/m] at ``points`` (..., 3) -> (..., 3)."""
        return self._evaluate(points, t)[1]


class PaperField(DustDevilField):
    """The paper's field: E = S / r^2 (horizontal r), flat at ``cap`` V/m inside the core."""

    def __init__(self, devils: Sequence[DustDevil], cap: float = MARS_BREAKDOWN_V_PER_M) -> None:
        if not cap > 0:
            raise ValueError(f"cap must be > 0 V/m, got {cap}")
        super().__init__(devils)
        self.cap = float(cap)

    def core_radius(self, devil: DustDevil) -> float:
        """Radius [m] inside which the field is capped: sqrt(|S| / cap)."""
        return math.sqrt(abs(devil.strength) / self.cap)

    def _profile(self, dx, dy, z, devil):
        s = devil.strength
        r2 = np.maximum(dx * dx + dy * dy, self.core_radius(devil) ** 2)
        inside = dx * dx + dy * dy < self.core_radius(devil) ** 2
        value = s / r2
        # d(S/r^2)/dx = -2 S dx / r^4; zero on the flat core.
        coef = np.where(inside, 0.0, -2.0 * s / (r2 * r2))
        grad = np.stack([coef * dx, coef * dy, np.zeros_like(dx)], axis=-1)
        return value, grad

    def _value_profile(self, dx, dy, z, devil):
        return devil.strength / np.maximum(dx * dx + dy * dy, self.core_radius(devil) ** 2)


class ImageChargeField(DustDevilField):
    """Point charge at height H over conducting ground (method of images); see module docs."""

    def __init__(
        self, devils: Sequence[DustDevil], breakdown: float | None = MARS_BREAKDOWN_V_PER_M
    ) -> None:
        if breakdown is not None and not breakdown > 0:
            raise ValueError(f"breakdown must be > 0 V/m or None, got {breakdown}")
        super().__init__(devils)
        self.breakdown = breakdown

    @staticmethod
    def charge(devil: DustDevil) -> float:
        """The charge Q [C] that gives ground field E0 under the devil: E0 = -2kQ/H^2."""
        return -devil.strength * devil.height**2 / (2.0 * COULOMB_K)

    def _profile(self, dx, dy, z, devil):
        h = devil.height
        kq = -devil.strength * h * h / 2.0  # k·Q, so that E_z(0, 0, 0) = E0
        rho2 = dx * dx + dy * dy
        value = np.zeros_like(rho2)
        gx = np.zeros_like(rho2)
        gy = np.zeros_like(rho2)
        gz = np.zeros_like(rho2)
        # Real charge at +H (sign +1) and image at -H (sign -1): E_z = kQ Σ s·a/(rho²+a²)^{3/2},
        # a = z - s·H.
        for sign in (1.0, -1.0):
            a = z - sign * h
            d2 = rho2 + a * a
            d3 = d2 * np.sqrt(d2)
            d5 = d3 * d2
            value += sign * kq * a / d3
            gx += sign * kq * (-3.0 * a * dx / d5)
            gy += sign * kq * (-3.0 * a * dy / d5)
            gz += sign * kq * ((rho2 - 2.0 * a * a) / d5)
        return value, np.stack([gx, gy, gz], axis=-1)

    def value(self, points, t=0.0):
        value = super().value(points, t)
        if self.breakdown is not None:
            value = np.clip(value, -self.breakdown, self.breakdown)
        return value

    def _evaluate(self, points, t):
        value, grad = super()._evaluate(points, t)
        if self.breakdown is not None:
            clipped = np.abs(value) > self.breakdown
            value = np.clip(value, -self.breakdown, self.breakdown)
            grad = np.where(clipped[..., None], 0.0, grad)
        return value, grad


FIELD_KINDS = ("paper", "physical")


def make_field(kind: str, devils: Sequence[DustDevil], cap: float | None = None) -> DustDevilField:
    """The field model named ``kind`` ("paper" or "physical") over ``devils``.

    ``cap`` overrides the paper-mode core cap or the physical-mode breakdown clip [V/m].
    """
    if kind == "paper":
        return PaperField(devils, cap=MARS_BREAKDOWN_V_PER_M if cap is None else cap)
    if kind == "physical":
        return ImageChargeField(devils, breakdown=MARS_BREAKDOWN_V_PER_M if cap is None else cap)
    raise ValueError(f"unknown field kind {kind!r}; known: {', '.join(FIELD_KINDS)}")
