"""Seeded fractal (1/f^beta) noise by spectral synthesis.

Spectral synthesis gives any W x H field in one FFT, with a single ``beta`` setting the
roughness: beta ~ 2 gives blob-like highlands, larger beta smoother relief. The field is
synthesised on a grid twice the size and cropped, so it does not wrap around at the edges.
"""

from __future__ import annotations

import numpy as np


def fractal_noise(
    rng: np.random.Generator, height: int, width: int, beta: float = 2.4
) -> np.ndarray:
    """A (height, width) float64 field scaled to [0, 1]."""
    if height < 1 or width < 1:
        raise ValueError(f"noise size must be positive, got {height}x{width}")
    big_h, big_w = 2 * height, 2 * width
    white = rng.standard_normal((big_h, big_w))
    fy = np.fft.fftfreq(big_h)[:, None]
    fx = np.fft.rfftfreq(big_w)[None, :]
    f = np.hypot(fx, fy)
    f[0, 0] = 1.0  # the mean is removed below; avoid dividing by zero
    spectrum = np.fft.rfft2(white) / f ** (beta / 2.0)
    spectrum[0, 0] = 0.0
    field = np.fft.irfft2(spectrum, s=(big_h, big_w))[:height, :width]
    lo, hi = field.min(), field.max()
    if hi - lo < 1e-12:
        return np.zeros((height, width))
    return (field - lo) / (hi - lo)
