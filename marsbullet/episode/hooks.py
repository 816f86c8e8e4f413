"""Hooks every mission can use."""

from __future__ import annotations

from typing import Any

from marsbullet.brain.events import Event, EventKind
from marsbullet.episode.loop import Episode, Hook

# Prediction events repeat what the anomaly record keeps per step (``predictions``).
UNLOGGED = frozenset({EventKind.PREDICTION})


class EventLog(Hook):
    """Keeps every event (but predictions) for the run record's ``events``."""

    def __init__(self) -> None:
        self.events: list[Event] = []

    def on_event(self, episode: Episode, event: Event) -> None:
        if event.kind not in UNLOGGED:
            self.events.append(event)

    def to_json(self) -> list[dict[str, Any]]:
        return [e.to_json() for e in self.events]
