"""Run command "anomaly": dust-devil location and strength estimation on the grid body.

The paper's Section III-B: robots start at fixed equidistant points on a flat map, follow the
field gradient (20 % random moves, ±45° deviation) and predict the devil's position and strength
every step with ``extended_gradients`` (or a second estimator). Beyond the paper: the physical
(image-charge) field, moving devils with lifetimes, several devils, field-mill errors.

Step k (0-based) is: every robot moves one cell, reads the field at its new cell centre at time
t = (k + 1)·step_seconds, then every robot predicts (each robot also reads its start cell at
t = 0); the call order is :class:`marsbullet.episode.anomaly.AnomalyEpisode`. Errors of step k
are measured against the devils active at that time; with several devils a robot's prediction
is scored against the *nearest* active devil (distance, and strength error vs that devil's
strength).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from contextlib import ExitStack
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import Field as PField
from pydantic import ValidationInfo, field_validator

from marsbullet.bodies.grid.anomaly import GridAnomalyBody
from marsbullet.brain.anomaly import AnomalyTeam, GradientPolicy, make_estimator
from marsbullet.brain.anomaly.array import ArrayTeam, formation_posts
from marsbullet.brain.anomaly.joining import TrackJoin
from marsbullet.brain.anomaly.multi import MultiSource
from marsbullet.brain.anomaly.passes import PassFitter
from marsbullet.core.config import StrictModel
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams, check_seed
from marsbullet.episode import Hook, Outcome
from marsbullet.episode.anomaly import (
    SCORE_KEYS,
    AnomalyEpisode,
    AnomalyRecorder,
    round_value,
    score_step,
)
from marsbullet.episode.devils import score_passes, static_matching
from marsbullet.episode.hooks import EventLog
from marsbullet.fields import (
    MARS_BREAKDOWN_V_PER_M,
    DevilPlacement,
    DustDevil,
    FieldMill,
    make_field,
)
from marsbullet.missions.prepared import PreparedRun, run_prepared

if TYPE_CHECKING:  # the physics body is imported only when a run asks for it
    from marsbullet.bodies.physics.config import PhysicsConfig

__all__ = ["SCORE_KEYS", "Params", "run", "score_step", "start_cells"]

#: Default strength per field mode: paper S in V·m (= V/m·m^2; 25 kV/m at 1 m, 5 kV/m at
#: 2.2 m — Earth-like peak fields, Farrell 2004); physical E0 = peak ground field in V/m.
DEFAULT_STRENGTH = {"paper": 25_000.0, "physical": 5_000.0}
STRENGTH_UNITS = {"paper": "V*m", "physical": "V/m"}
#: What a dust-devil study is about (Figs 4-5), shown first by ``marsbullet report``.
REPORT_METRICS = (
    "final_distance_error",
    "final_strength_error",
    "team_distance_error",
    "distance_error",
    "strength_error",
)


class Params(StrictModel):
    """Inputs of one anomaly run (seed excluded). Lengths in m, times in s, fields in V/m."""

    robots: int = PField(2, ge=1, le=50, description="number of robots (1-50)")
    share: bool = PField(True, description="share gradients and readings between robots")
    estimator: Literal["extended_gradients", "nls", "nls_moving", "multi", "passes"] = PField(
        "extended_gradients",
        description="extended_gradients (the paper) | nls (least squares) | nls_moving "
        "(least squares with a moving devil) | multi (several static devils, K by BIC) | "
        "passes (tracks of passing devils from standing mills; --strategy array)",
    )
    strategy: Literal["gradient", "array"] = PField(
        "gradient",
        validate_default=True,  # the estimator check runs for the default strategy too
        description="gradient: the paper's gradient chase | array: drive to a formation, park "
        "and listen (grid body; --estimator passes)",
    )
    formation: Literal["line", "triangle", "grid"] = PField(
        "line",
        description="array: line (across the wind) | triangle | grid (a spread lattice)",
    )
    formation_spacing: float = PField(25.0, gt=0, description="array: spacing of the posts [m]")
    wind_deg: float = PField(
        0.0,
        ge=-360,
        le=360,
        description="array: expected direction devils travel [deg from +x]; the line stands "
        "across it",
    )
    array_centre: tuple[float, float] | None = PField(
        None, description="array: centre of the formation [m]; none: the map's centre"
    )
    k_max: int = PField(4, ge=1, le=8, description="multi, passes: most devils in one fit")
    track_lifetimes: bool = PField(
        False,
        description="passes: devils are born and die (a campaign): fit each track's existence "
        "window and report only plausible tracks (speed <= 40 m/s, position known to 25 m)",
    )
    join_tracks: bool = PField(
        False,
        description="array: join the tracks of consecutive listening events that continue "
        "each other (one devil living longer than an event: one track)",
    )
    reform_downwind: float = PField(
        0.0,
        ge=0,
        le=10_000,
        description="array: after a detection move the formation this far [m] along the "
        "fitted heading (downwind) and park again; 0: stay",
    )
    field: Literal["paper", "physical"] = PField(
        "paper", description="field model: paper (S/r^2, capped) | physical (image charge)"
    )
    # map and time
    width: int = PField(100, ge=8, le=2000, description="map width in cells")
    height: int = PField(100, ge=8, le=2000, description="map height in cells")
    cell_size: float = PField(1.0, gt=0, le=1000, description="metres per cell")
    steps: int = PField(100, ge=1, le=100_000, description="number of steps")
    step_seconds: float = PField(
        5.0,
        gt=0,
        le=86_400,
        description="duration of one step in s (one cell per step: 0.2 m/s rover)",
    )
    start_radius: float = PField(
        0.3, gt=0, le=0.5, description="radius of the robots' start circle / min(width, height)"
    )
    # dust devils
    strength: float | None = PField(
        None,
        description="devil strength (paper field: V*m, default 25000; physical: peak ground "
        "field V/m, default 5000); none: the field's default",
    )
    charge_height: float = PField(75.0, gt=0, description="physical field: charge height H [m]")
    cap: float = PField(
        MARS_BREAKDOWN_V_PER_M,
        gt=0,
        description="field cap [V/m]: the paper field's core, the physical field's breakdown",
    )
    devils: int = PField(
        1, ge=0, le=100, description="randomly placed devils (ignored with --devil-list)"
    )
    devil_list: list[DevilPlacement] | None = PField(
        None,
        description='explicitly placed devils, e.g. "x=20,y=70;x=80,y=30,strength=9e3" '
        "(keys: x, y, strength, vx, vy, height, t_start, lifetime); replaces --devils",
    )
    devil_margin: float = PField(
        10.0, ge=0, description="random devils stay this far from the map edges [m]"
    )
    moving: float = PField(
        0.0, ge=0, description="random devils' speed [m/s], uniform random heading"
    )
    lifetime: float | None = PField(
        None, gt=0, description="random devils' lifetime [s]; none: forever"
    )
    # field mill (per robot: offset drawn uniformly in ±mill_offset)
    mill_sigma: float = PField(0.0, ge=0, description="field-mill noise sigma [V/m]")
    mill_offset: float = PField(
        0.0, ge=0, description="field-mill offset bound [V/m] (per robot, uniform in +-bound)"
    )
    mill_gain: float = PField(1.0, gt=0, description="field-mill mount gain")
    mill_range: float | None = PField(
        None, gt=0, description="field-mill full-scale range [V/m]; none: unlimited"
    )
    # policy
    p_random: float = PField(0.2, ge=0, le=1, description="probability of a random move")
    deviation_deg: float = PField(
        45.0, ge=0, le=180, description="deviation of a random move from the gradient [deg]"
    )
    # gradient estimate
    grad_radius: float = PField(
        2.5, gt=0, description="radius of the readings a gradient is fitted to [cells]"
    )
    # extended_gradients
    scaling_factor: float = PField(
        5.0, gt=0, description="extended_gradients: length factor of the gradient lines"
    )
    top_n: int = PField(5, ge=0, description="extended_gradients: strongest readings used")
    eps: float = PField(1.0, gt=0, description="extended_gradients: DBSCAN eps [m]")
    min_samples: int = PField(2, ge=1, description="extended_gradients: DBSCAN min_samples")
    cluster_choice: Literal["strongest", "largest"] = PField(
        "strongest", description="extended_gradients: which DBSCAN cluster is the devil"
    )
    magnitude: Literal["field", "gradient"] = PField(
        "field", description="extended_gradients: rank readings by field or by gradient"
    )
    n_recent: int = PField(20, ge=1, description="extended_gradients: recent readings used")
    trim: float = PField(
        0.2, ge=0, lt=0.5, description="extended_gradients: trimmed fraction of strength estimates"
    )
    strength_min_distance: float = PField(
        5.0, ge=0, description="extended_gradients: closest reading used for strength [m]"
    )
    # nls
    nls_model: Literal["auto", "inverse_square", "image_charge"] = PField(
        "auto", description="nls: field model fitted (auto: the run's field)"
    )
    # body (docs/anomaly.md "The physics body")
    body: Literal["grid", "physics"] = PField(
        "grid", description="grid: the paper's ABM; physics: PyBullet rovers, same brain"
    )
    map: str | None = PField(
        None,
        description="None: the open width x height field (grid; physics uses flat); "
        "flat | rugged | PATH: a hazard map whose size replaces width x height and whose "
        "impassable cells are never entered, on either body",
    )
    readings: Literal["per_cell", "track"] = PField(
        "per_cell",
        description="physics: one mill reading per step at the end of the drive (per_cell) or "
        "every sample along the track at mill_rate (track)",
    )
    max_speed: float = PField(0.2, gt=0, description="physics: rover cruise speed [m/s]")
    step_timeout: float = PField(
        30.0,
        gt=0,
        le=3600,
        description="physics: longest drive of one step [s] before it is cut off",
    )
    mill_rate: float = PField(
        20.0,
        gt=0,
        le=1000,
        description="field-mill sample rate [Hz]: physics, and the array's parked mills",
    )
    mill_lag: float = PField(0.1, ge=0, description="physics: field-mill response time [s]")
    fidelity: Literal["full", "adaptive"] = PField(
        "adaptive",
        description="physics body: adaptive drives a rover kinematically on open ground and "
        "simulates contacts elsewhere (mill samples on the kinematic path); full simulates "
        "contacts always (docs/physics.md, Fidelity)",
    )
    # output
    record_tracks: bool = PField(
        True, description="record tracks and per-step predictions in the run record"
    )

    @field_validator("strategy")
    @classmethod
    def _strategy_and_estimator(cls, value: str, info: ValidationInfo) -> str:
        estimator = info.data.get("estimator", "extended_gradients")
        if value == "array" and estimator != "passes":
            raise ValueError("the array's estimator is the pass fit: give --estimator passes")
        if value == "gradient" and estimator == "passes":
            raise ValueError("passes needs standing mills: give --strategy array")
        return value

    @field_validator("join_tracks", "reform_downwind")
    @classmethod
    def _array_only(cls, value: Any, info: ValidationInfo) -> Any:
        # an option that changes nothing is refused, not silently keyed (docs/sweeps.md)
        name = info.field_name
        if value != Params.model_fields[name].default and info.data.get("strategy") != "array":
            raise ValueError(f"{name} is an option of the array: give --strategy array")
        return value

    @field_validator("fidelity")
    @classmethod
    def _fidelity_needs_physics(cls, value: str, info: ValidationInfo) -> str:
        # an option that changes nothing is refused, not silently keyed (docs/sweeps.md)
        if value != "adaptive" and info.data.get("body", "grid") == "grid":
            raise ValueError("the grid body has no contacts: fidelity full needs body physics")
        return value

    def model_dump(self, **kwargs: Any) -> dict[str, Any]:
        # The array's and the multi-source fits' parameters at their defaults are left out:
        # the dump (run record, sweep run keys) of every earlier run stays what it was.
        out = super().model_dump(**kwargs)
        for name in ARRAY_PARAMS:
            if getattr(self, name) == Params.model_fields[name].default:
                out.pop(name, None)
        if self.body == "grid" and self.fidelity == Params.model_fields["fidelity"].default:
            out.pop("fidelity", None)  # the physics body's setting: grid records stay as they were
        return out


#: Parameters added with the array strategy and the multi-source fits (dropped from dumps at
#: their defaults).
ARRAY_PARAMS = (
    "strategy",
    "formation",
    "formation_spacing",
    "wind_deg",
    "array_centre",
    "k_max",
    "track_lifetimes",
    "join_tracks",
    "reform_downwind",
)


def start_cells(n: int, width: int, height: int, radius_frac: float) -> list[tuple[int, int]]:
    """Fixed, equidistant start cells: n points evenly spaced on a circle about the centre.

    Radius ``radius_frac · min(width, height)``; the first robot sits straight above the centre
    (angle 90°), the rest follow counter-clockwise at 360°/n.
    """
    r = radius_frac * min(width, height)
    cells = []
    for k in range(n):
        a = math.pi / 2 + 2 * math.pi * k / n
        # Rounded before floor so cos(270°) = -1.8e-16 does not move a robot by a cell.
        x = min(width - 1, max(0, math.floor(round(width / 2 + r * math.cos(a), 9))))
        y = min(height - 1, max(0, math.floor(round(height / 2 + r * math.sin(a), 9))))
        cells.append((x, y))
    return cells


def _devils(p: Params, streams: Streams) -> list[DustDevil]:
    strength = DEFAULT_STRENGTH[p.field] if p.strength is None else p.strength
    w, h = p.width * p.cell_size, p.height * p.cell_size
    if p.devil_list is not None:
        for k, d in enumerate(p.devil_list):
            for name, v, hi in (("x", d.x, w), ("y", d.y, h)):
                if not 0.0 <= v <= hi:
                    raise InputError(
                        f"devil_list.{k}.{name}",
                        f"dust devil at {v} m is outside the map [0, {hi}]",
                    )
        return [d.to_devil(strength, p.charge_height) for d in p.devil_list]
    if 2 * p.devil_margin >= min(w, h):
        raise InputError("devil_margin", f"{p.devil_margin} m leaves no room on the map")
    rng = streams.rng("devils")
    out = []
    for _ in range(p.devils):
        x, y = rng.uniform(p.devil_margin, w - p.devil_margin, 2)
        heading = rng.uniform(0, 2 * math.pi)
        out.append(
            DustDevil(
                float(x),
                float(y),
                strength,
                vx=p.moving * math.cos(heading),
                vy=p.moving * math.sin(heading),
                height=p.charge_height,
                lifetime=math.inf if p.lifetime is None else p.lifetime,
            )
        )
    return out


def _saturation(p: Params) -> float:
    sat = 0.98 * (p.cap * p.mill_gain - p.mill_offset - 3.0 * p.mill_sigma)
    if p.mill_range is not None:
        sat = min(sat, 0.999 * p.mill_range)
    return sat


def _model(p: Params) -> str:
    if p.nls_model != "auto":
        return p.nls_model
    return "inverse_square" if p.field == "paper" else "image_charge"


def _pass_fitter(p: Params) -> PassFitter:
    sat = _saturation(p)
    return PassFitter(
        model=_model(p),
        sigma=None,  # each mill's noise, from its own series
        saturation=sat if sat > 0 else None,
        k_max=p.k_max,
        sigma_floor=max(1e-3 * max(sat, 0.0), 1e-3),
        # mills on one line cannot tell a track from its mirror image: the wind decides
        wind_deg=p.wind_deg if p.formation == "line" else None,
        windows=p.track_lifetimes,
        # the physics body's mills lag (the grid's read the field as it is)
        lag=p.mill_lag if p.body == "physics" else 0.0,
    )


def array_posts(p: Params) -> np.ndarray:
    """The array's posts [m] (InputError naming ``formation_spacing`` if one is off the map)."""
    w, h = p.width * p.cell_size, p.height * p.cell_size
    centre = (w / 2, h / 2) if p.array_centre is None else p.array_centre
    posts = formation_posts(p.formation, p.robots, centre, p.formation_spacing, p.wind_deg)
    if ((posts < 0) | (posts >= [w, h])).any():
        raise InputError(
            "formation_spacing",
            f"a {p.formation} of {p.robots} posts {p.formation_spacing:g} m apart about "
            f"({centre[0]:g}, {centre[1]:g}) leaves the {w:g} x {h:g} m map",
        )
    return posts


def _estimator(p: Params):
    if p.estimator == "extended_gradients":
        return make_estimator(
            "extended_gradients",
            scaling_factor=p.scaling_factor,
            top_n=p.top_n,
            eps=p.eps,
            min_samples=p.min_samples,
            n_recent=p.n_recent,
            trim=p.trim,
            strength_min_distance=p.strength_min_distance,
            cluster_choice=p.cluster_choice,
            magnitude=p.magnitude,
        )
    model = _model(p)
    # Readings at the cap (field core or breakdown) or the mill's range carry no shape: censor
    # everything at or above the lowest value a mill inside the capped core can show
    # (gain·cap − |offset| − 3 sigma), with 2 % margin for cells just outside the core.
    sat = _saturation(p)
    if p.estimator == "multi":
        return MultiSource(
            model=model,
            # the mill's own noise: the fit's model is the field's, so no model error is added
            sigma=p.mill_sigma if p.mill_sigma > 0 else max(1e-3 * max(sat, 0.0), 1e-3),
            rel_error=0.0,
            saturation=sat if sat > 0 else None,
            k_max=p.k_max,
            scaling_factor=p.scaling_factor,
            eps=p.eps,
            min_samples=p.min_samples,
            # a devil stands on the site, its charge no higher than 2x the fit's start height
            bounds=(0.0, 0.0, p.width * p.cell_size, p.height * p.cell_size),
            max_height=150.0,
        )
    return make_estimator(
        p.estimator,
        model=model,
        saturation=sat if sat > 0 else None,
        sigma=max(p.mill_sigma, 1e-3 * max(sat, 0.0), 1e-3),
    )


#: A found source farther than this from every devil [m] is a false detection.
PASS_GATE = 50.0


def _rounded(obj: Any) -> Any:
    """``obj`` with every float rounded for the record (strict JSON, no -0.0)."""
    if isinstance(obj, dict):
        return {k: _rounded(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_rounded(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    return round_value(float(obj))


def _devil_json(d: DustDevil) -> dict[str, Any]:
    return {
        "x": round_value(d.x),
        "y": round_value(d.y),
        "strength": d.strength,
        "vx": round_value(d.vx),
        "vy": round_value(d.vy),
        "height": d.height,
        "t_start": d.t_start,
        "lifetime": round_value(d.lifetime),
    }


def nearest_passable(
    cells: Sequence[tuple[int, int]], passable: np.ndarray
) -> list[tuple[int, int]]:
    """Each cell, or — when it is impassable — the passable cell nearest to it (Euclidean; ties:
    lower y, then lower x). Both bodies use it, so start points stay paired on rugged maps."""
    ys, xs = np.nonzero(passable)
    if len(xs) == 0:
        raise InputError("map", "the map has no passable cell")
    out = []
    for x, y in cells:
        if passable[y, x]:
            out.append((int(x), int(y)))
            continue
        j = int(np.argmin((xs - x) ** 2 + (ys - y) ** 2))  # row-major: ties to lower y, x
        out.append((int(xs[j]), int(ys[j])))
    return out


def _terrain(p: Params, maps=None):
    """The hazard map (None: the open field of the paper) and the params with its size."""
    name = p.map if p.map is not None else ("flat" if p.body == "physics" else None)
    if name is None:
        return None, p
    from marsbullet.terrain.maps import load_cached

    terrain = load_cached(name, maps, "map")
    h, w = terrain.shape
    return terrain, p.model_copy(update={"width": w, "height": h})


def _check_terrain(p: Params, terrain) -> None:
    if terrain is None:
        return
    if not terrain.passable.any():
        raise InputError("map", "the map has no passable cell")
    if p.body == "physics":
        from marsbullet.terrain.heightfield import HeightfieldConfig, check_size

        check_size(terrain.shape, HeightfieldConfig(cell_size=p.cell_size))


def check(params: Params, maps=None) -> None:
    """The run's input checks without running (a sweep calls it for every parameter set):
    the map, the devils' placement on it, the physics heightfield's size."""
    terrain, p = _terrain(params, maps)
    _check_terrain(p, terrain)
    _devils(p, Streams(0))
    if p.strategy == "array":
        array_posts(p)


def input_files(params: Params) -> dict[str, str]:
    """Parameters naming input files (their content is part of a sweep's run key)."""
    from marsbullet.terrain.maps import map_file

    path = map_file(params.map)
    return {} if path is None else {"map": path}


def run(
    params: Params, seed: int, hooks: Sequence[Hook] = (), physics: PhysicsConfig | None = None
) -> dict[str, Any]:
    return run_prepared(prepare(params, seed, hooks, physics=physics))


def prepare(
    params: Params, seed: int, hooks: Sequence[Hook] = (), physics: PhysicsConfig | None = None
) -> PreparedRun:
    """Field, team, body and hooks of one run, ready for the episode loop."""
    seed = check_seed(seed)  # the Python API too: a bool is no seed, numpy ints become int
    from marsbullet.episode.loop import check_run_inputs

    params, hooks = check_run_inputs(params, Params, hooks)  # named errors, not deep ones
    terrain, p = _terrain(params)
    _check_terrain(p, terrain)
    streams = Streams(seed)
    devils = _devils(p, streams)
    field = make_field(p.field, devils, cap=p.cap)
    starts = start_cells(p.robots, p.width, p.height, p.start_radius)
    if terrain is not None:
        starts = nearest_passable(starts, terrain.passable)
    resources = ExitStack()
    if p.body == "physics":
        body, extra = _physics_body(p, terrain, field, seed, starts, resources, physics)
    else:
        mills = []
        for i in range(p.robots):
            off = float(streams.rng("mill", i).uniform(-p.mill_offset, p.mill_offset))
            mills.append(FieldMill(p.mill_sigma, off, p.mill_gain, p.mill_range))
        body = GridAnomalyBody(
            p.width,
            p.height,
            starts,
            field,
            mills,
            [streams.rng("sensor", i) for i in range(p.robots)],
            cell_size=p.cell_size,
            step_seconds=p.step_seconds,
            passable=None if terrain is None else terrain.passable,
            listen_rate=p.mill_rate if p.strategy == "array" else None,
        )
        grid_extra = (
            {}
            if terrain is None
            else {"map_name": terrain.name, "sim_time": round_value(body.step_seconds * p.steps)}
        )

        def extra() -> dict[str, Any]:
            return grid_extra

    policy_rngs = [streams.rng("policy", i) for i in range(p.robots)]
    field_model = "inverse_square" if p.field == "paper" else "image_charge"
    if p.strategy == "array":
        posts = array_posts(p)
        gate = {"max_speed": 40.0, "max_sigma": 25.0} if p.track_lifetimes else {}
        join = TrackJoin() if p.join_tracks else None
        team = ArrayTeam(
            posts,
            _pass_fitter(p),
            cell_size=p.cell_size,
            join=join,
            reform=p.reform_downwind,
            site=(p.width * p.cell_size, p.height * p.cell_size),
            **gate,
        )
        comparable = _model(p) == field_model
    else:
        estimator = _estimator(p)
        comparable = estimator.strength_model == field_model
        team = AnomalyTeam(
            p.robots,
            GradientPolicy(p.p_random, p.deviation_deg),
            estimator,
            p.share,
            cell_size=p.cell_size,
            grad_radius=p.grad_radius,
        )
    episode = AnomalyEpisode(team, body, policy_rngs, p.steps)
    episode.field = field  # ground truth, for hooks that score (never read by the brain)
    recorder = AnomalyRecorder(field, comparable, tracks=p.record_tracks)
    events = EventLog()

    def record(outcome: Outcome) -> dict[str, Any]:
        scores = recorder.record()
        series = scores.pop("series")
        return {
            "command": "anomaly",
            "seed": seed,
            "params": p.model_dump(mode="json"),
            "termination": outcome.termination.value,
            "steps": outcome.ticks,
            "strength_units": STRENGTH_UNITS[p.field],
            "strength_comparable": comparable,
            "devils": [_devil_json(d) for d in devils],
            "starts": [list(c) for c in starts],
            **scores,
            "series": series,
            "events": events.to_json(),
            **extra(),
            **several(),
        }

    def several() -> dict[str, Any]:
        """The array's tracks and the multi-source fit's sources, matched to the devils."""
        if p.strategy == "array":
            team.finish()
            # scored about where the formation first stood (it may have re-formed since)
            centre = team.first_posts.mean(axis=0)
            out = {
                "posts": [[round_value(x), round_value(y)] for x, y in team.first_posts],
                "passes": [_rounded(s.to_json()) for s in team.tracks],
                "pass_fits": [_rounded(f) for f in team.fits],
                "pass_scores": _rounded(
                    score_passes(team.tracks, devils, centre, (0.0, episode.time), PASS_GATE)
                ),
            }
            if p.reform_downwind > 0:
                out["reforms"] = _rounded(team.reforms)
            return out
        if p.estimator == "multi":
            last = episode.predictions
            sources = next((q.info["sources"] for q in last if "sources" in q.info), [])
            return {
                "sources": [_rounded(s) for s in sources],
                "source_scores": _rounded(
                    static_matching(
                        sources, field.active_devils(episode.time), episode.time, PASS_GATE
                    )
                ),
            }
        return {}

    return PreparedRun(episode, [recorder, events, *hooks], p.steps, recorder, record, resources)


def _physics_body(p, terrain, field, seed, starts, resources: ExitStack, physics=None):
    """The same team on PyBullet rovers (imports PyBullet only when asked for): the body and
    the physics figures the record adds (read while the world is open)."""
    import time

    from marsbullet.bodies.physics.anomaly import PhysicsAnomalyBody, ShiftedClock
    from marsbullet.bodies.physics.config import PhysicsConfig
    from marsbullet.bodies.physics.sensors import MillSpec
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    wall0 = time.perf_counter()
    spec = MillSpec(
        noise=p.mill_sigma,
        offset_max=p.mill_offset,
        saturation=math.inf if p.mill_range is None else p.mill_range,
        rate=p.mill_rate,
        lag=p.mill_lag,
        gain=p.mill_gain,
    )
    settle = 1.0
    world_field = ShiftedClock(field, settle)  # mission t = 0 after settling, as on the grid
    # physics: the settings (None: the defaults); the run's fidelity always applies
    config = dataclasses.replace(physics or PhysicsConfig(renderer=False), fidelity=p.fidelity)
    hf = HeightfieldConfig(cell_size=p.cell_size)
    world = resources.enter_context(
        PhysicsWorld(terrain, config, seed=seed, heightfield=hf, field=world_field)
    )
    body = PhysicsAnomalyBody(
        world,
        starts,
        terrain.passable,
        spec,
        readings=p.readings,
        max_speed=p.max_speed,
        step_timeout=p.step_timeout,
        settle=settle,
        # the array's parked rovers listen, and a step with nobody driving lasts step_seconds
        listen_seconds=p.step_seconds if p.strategy == "array" else None,
    )

    def extra() -> dict[str, Any]:
        return {
            "map_name": terrain.name,
            "sim_time": round_value(body.sim_time),
            "distance_driven": round_value(body.distance_driven()),
            "failed_moves": dict(body.failed_moves),
            "tipped": sum(r.status == "tipped" for r in body.rovers),
            "fell_through_terrain": sum(r.status == "fell_through_terrain" for r in body.rovers),
            "timing": {
                "wall_s": round(time.perf_counter() - wall0, 3),
                "cost": world.cost.as_dict(),  # bodies/physics/cost.py
            },
        }

    return body, extra


def summary(record: dict[str, Any]) -> str:
    """Two human lines about a run record (what ``marsbullet anomaly`` prints without --json)."""

    def fmt(v: float | None, unit: str) -> str:
        return "n/a" if v is None else f"{v:.3g} {unit}"

    p = record["params"]
    return (
        f"anomaly: {p['robots']} robot(s), {'shared' if p['share'] else 'not shared'}, "
        f"{p['estimator']}, {p['field']} field, {len(record['devils'])} devil(s), "
        f"seed {record['seed']}\n"
        f"final distance error {fmt(record['final_distance_error'], 'm')}, "
        f"final strength error "
        f"{fmt(record['final_strength_error'], record['strength_units'])}"
    ) + (
        f"\n{p['body']} body, map {record['map_name']}: {record['sim_time']:.0f} s simulated"
        if "sim_time" in record
        else ""
    )
