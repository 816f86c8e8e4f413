"""``none``: never transfer (pure exploration, for reference): every moment is ignored."""

from __future__ import annotations

from marsbullet.brain.exploration.strategies.interface import Strategy


class NoTransfers(Strategy):
    name = "none"
