"""The anomaly mission's step: the call order between the anomaly brain and any body.

Written once for every body implementing :class:`~marsbullet.brain.anomaly.body.AnomalyBody`::

    start:  body.start(); every robot observes its first readings (step -1)
    tick:   every robot decides a neighbour move from where it stands:  body.command(k, ..)
            the body carries the moves out:                             t = body.advance()
            every robot observes the readings it took:                  team.observe(..)
            the team predicts; a PREDICTION event goes to the hooks

Scoring against the ground truth is a hook (:class:`AnomalyRecorder`): the brain never sees
the devils.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from marsbullet.brain.anomaly.body import AnomalyBody
from marsbullet.brain.anomaly.extended import Prediction
from marsbullet.brain.anomaly.team import AnomalyTeam
from marsbullet.brain.events import Event, EventKind
from marsbullet.episode.loop import Hook, Termination

SCORE_KEYS = (
    "distance_error",
    "strength_error",
    "relative_strength_error",
    "team_distance_error",
)


class AnomalyEpisode:
    """``steps`` steps of the anomaly team on ``body``."""

    mission = "anomaly"

    def __init__(
        self,
        team: AnomalyTeam,
        body: AnomalyBody,
        policy_rngs: Sequence[np.random.Generator],
        steps: int,
    ) -> None:
        self.team, self.body, self.steps = team, body, steps
        self.policy_rngs = list(policy_rngs)
        self.time = 0.0  # [s] at the end of the last step
        self.step = -1  # 0-based index of the last step run
        self.predictions: list[Prediction] = []
        # moves a policy ordered for the next tick, by robot (marsbullet.envs); others decide
        self.orders: dict[int, tuple[int, int]] = {}
        self.field: Any = None  # the ground truth, for hooks that score (the brain never sees it)
        self._events: list[Event] = []

    def start(self) -> None:
        self.body.start()
        self._observe(-1)

    def _observe(self, step: int) -> None:
        for i in range(self.body.n_robots):
            for x, y, t, v in self.body.readings(i):
                self.team.observe(i, x, y, t, v, step)

    def tick(self, tick: int) -> None:
        team, body = self.team, self.body
        step = tick - 1
        orders, self.orders = self.orders, {}
        for i in range(body.n_robots):
            move = orders.get(i)
            if move is None:  # the team's own policy (a run command: always)
                x, y = body.location(i)
                move = team.decide(i, x, y, body.allowed_moves(i), self.policy_rngs[i])
            body.command(i, move)
        self.time = body.advance()
        self._observe(step)
        self.step = step
        self.predictions = team.predict()
        self._events.append(Event(tick, EventKind.PREDICTION, -1, value=self.time))

    def drain_events(self) -> list[Event]:
        events, self._events = self._events, []
        return events

    def termination(self) -> Termination | None:
        return Termination.COMPLETED if self.step + 1 >= self.steps else None


def score_step(
    predictions: Sequence[Prediction],
    active: Sequence[Any],
    t: float,
    comparable: bool,
) -> dict[str, float | None]:
    """One step's errors against the devils ``active`` at time ``t`` (ground truth).

    Each located robot prediction is scored against the nearest active devil: distance [m] and,
    when the estimator's strength is in the field's units (``comparable``), absolute and
    relative strength error vs that devil. Values are means over robots (None when no robot
    has a prediction or no devil is active); ``team_distance_error`` scores the team's mean
    prediction.
    """
    out: dict[str, float | None] = dict.fromkeys(SCORE_KEYS)
    if not active:
        return out
    dpos = np.array([d.position(t) for d in active]).reshape(-1, 2)
    dstr = np.array([d.strength for d in active])
    dist, serr, rerr = [], [], []
    for pred in predictions:
        if not pred.located:
            continue
        dd = np.hypot(dpos[:, 0] - pred.x, dpos[:, 1] - pred.y)
        j = int(np.argmin(dd))
        dist.append(float(dd[j]))
        if comparable and pred.strength is not None:
            serr.append(abs(pred.strength - dstr[j]))
            rerr.append(abs(pred.strength - dstr[j]) / abs(dstr[j]))
    for key, vals in (
        ("distance_error", dist),
        ("strength_error", serr),
        ("relative_strength_error", rerr),
    ):
        out[key] = float(np.mean(vals)) if vals else None
    team = AnomalyTeam.team_prediction(predictions)
    if team.located:
        out["team_distance_error"] = float(np.hypot(dpos[:, 0] - team.x, dpos[:, 1] - team.y).min())
    return out


def round_value(v: float | None, nd: int = 6) -> float | None:
    """Rounded for records; None for missing or non-finite values (strict JSON), no -0.0."""
    return None if v is None or not math.isfinite(v) else round(float(v), nd) + 0.0


def _triple(pred: Prediction) -> list[float | None] | None:
    if not pred.located:
        return None
    return [round_value(pred.x), round_value(pred.y), round_value(pred.strength)]


class AnomalyRecorder(Hook):
    """Scores every step against the ground truth ``field`` and keeps tracks and predictions."""

    def __init__(self, field: Any, comparable: bool, tracks: bool = True) -> None:
        self.field, self.comparable, self.keep_tracks = field, comparable, tracks
        self.scores: dict[str, list[float | None]] = {k: [] for k in SCORE_KEYS}
        self.tracks: list[list[list[int]]] = []
        self.predictions: list[list[Any]] = []
        self.team_predictions: list[Any] = []
        self.times: list[float] = []

    def on_start(self, episode: AnomalyEpisode) -> None:
        n = episode.body.n_robots
        self.tracks = [[list(episode.body.cell(i))] for i in range(n)]
        self.predictions = [[] for _ in range(n)]

    def after_tick(self, episode: AnomalyEpisode, tick: int) -> None:
        preds, t = episode.predictions, episode.time
        self.times.append(round_value(t))
        for i, pred in enumerate(preds):
            self.tracks[i].append(list(episode.body.cell(i)))
            self.predictions[i].append(_triple(pred))
        self.team_predictions.append(_triple(AnomalyTeam.team_prediction(preds)))
        active = self.field.active_devils(t)
        for key, value in score_step(preds, active, t, self.comparable).items():
            self.scores[key].append(round_value(value))

    def record(self) -> dict[str, Any]:
        dist_err, str_err = self.scores["distance_error"], self.scores["strength_error"]
        out: dict[str, Any] = {
            "distance_error": dist_err,
            "strength_error": str_err,
            "relative_strength_error": self.scores["relative_strength_error"],
            "team_distance_error": self.scores["team_distance_error"],
            "final_distance_error": dist_err[-1] if dist_err else None,
            "final_strength_error": str_err[-1] if str_err else None,
            "series": {"time": self.times},
        }
        if self.keep_tracks:
            out["tracks"] = self.tracks
            out["predictions"] = self.predictions
            out["team_predictions"] = self.team_predictions
        return out
