"""Where a run puts a dust devil: the placement spec the ``anomaly`` and ``drive`` commands share.

A :class:`DevilPlacement` is user input (world metres, validated, JSON types); :meth:`to_devil`
turns it into the :class:`~marsbullet.fields.dustdevil.DustDevil` the field models sum, filling
what it leaves open (strength, charge height) with the run's defaults.
"""

from __future__ import annotations

import math

from pydantic import Field

from marsbullet.core.config import StrictModel
from marsbullet.fields.dustdevil import DustDevil


class DevilPlacement(StrictModel):
    """One explicitly placed dust devil (world metres, seconds; strength in the field's units)."""

    x: float = Field(description="axis position x [m] at t_start")
    y: float = Field(description="axis position y [m] at t_start")
    strength: float | None = Field(
        None, description="source strength (paper field: V*m; physical: V/m); none: the run's"
    )
    vx: float = Field(0.0, description="translation velocity x [m/s]")
    vy: float = Field(0.0, description="translation velocity y [m/s]")
    height: float | None = Field(
        None, gt=0, description="charge height H [m] (physical field); none: the run's"
    )
    t_start: float = Field(0.0, ge=0, description="time the devil forms [s]")
    lifetime: float | None = Field(None, gt=0, description="lifetime [s]; none: forever")

    def to_devil(self, strength: float, height: float) -> DustDevil:
        """The field models' devil; ``strength`` and ``height`` fill what this leaves open."""
        return DustDevil(
            self.x,
            self.y,
            strength if self.strength is None else self.strength,
            vx=self.vx,
            vy=self.vy,
            height=height if self.height is None else self.height,
            t_start=self.t_start,
            lifetime=math.inf if self.lifetime is None else self.lifetime,
        )
