"""Run command ``explore``: communication-constrained exploration on the grid body.

Wires terrain, the exploration brain and a body (grid or physics) together, runs the one episode
loop until every accessible cell has been seen (or ``max_steps``), and returns the run record
(``command``, ``seed``, ``params``, metrics, ``series``, ``events``; wall clock under ``timing``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from marsbullet.bodies.grid.exploration import GridExplorationBody
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig, Goals
from marsbullet.brain.exploration.recorder import moves_metrics
from marsbullet.brain.kernels import Backend
from marsbullet.brain.planner import Planner
from marsbullet.core.config import StrictModel
from marsbullet.core.errors import InputError
from marsbullet.core.memory import peak_mb, reset_peak
from marsbullet.core.seeding import Streams, check_seed
from marsbullet.episode import Hook, Outcome
from marsbullet.episode.exploration import ExplorationEpisode, ExplorationRecorder
from marsbullet.episode.hooks import EventLog
from marsbullet.faults.hooks import FaultHook
from marsbullet.faults.spec import parse_faults
from marsbullet.missions.prepared import PreparedRun, run_prepared
from marsbullet.terrain.link import SHORT, LinkModel, link_model
from marsbullet.terrain.maps import (
    IMPASSABLE,
    MAX_SIDE,
    MapCache,
    TerrainMap,
    generate_rugged,
    load_cached,
    map_file,
)

if TYPE_CHECKING:  # the physics body is imported only when a run asks for it
    from marsbullet.bodies.physics.config import PhysicsConfig

#: Largest A* step cost of a hazard level: a path across the largest map stays far from float
#: overflow (a cost that sums to infinity would make every cell unreachable, a false "stall").
MAX_COST = 1e6

# The paper compares a minimum and a maximum connectionTime without giving values. These two
# bracket the calibrated Table I setting (docs/exploration.md): at 400 the base station's moves per
# cell seen match Table I within 0.07 for 1-5 robots.
CONNECTION_TIMES = {"min": 100.0, "max": 400.0}

#: What an exploration study is about, shown first by ``marsbullet report`` (unless the sweep
#: file names its own ``metrics``): Table I's moves per cell, the unique data at risk of Figs
#: 6-7, whether and how fast the map was explored, and the data lost with lost rovers.
REPORT_METRICS = (
    "movement_per_cell",
    "mean_unique_data",
    "completed",
    "steps",
    "cells_seen",
    "lost_unique_data",
)

# The brain's kernel backend per body: the one place it is chosen. Both give identical records.
# The grid body needs the compiled kernels' speed (tens of thousands of ticks a second); a
# physics run plans a few thousand times in minutes of stepSimulation, so it takes the numpy
# ones and never loads numba's LLVM (~110 MB of RSS; docs/physics.md).
KERNELS: dict[str, Backend] = {"grid": "numba", "physics": "numpy"}


class Params(StrictModel):
    """Inputs of one exploration run (seed excluded). Cells and ticks; see docs/exploration.md."""

    map: str = Field(
        "rugged",
        description="rugged | flat (the paper's canonical maps) | random (generated from the "
        "seed, see --size) | path to a .npz/.npy/.png hazard map",
    )
    size: tuple[int, int] = Field(
        (100, 100),
        description="W x H cells of the generated map (only with --map random)",
        json_schema_extra={"metavar": "WxH", "only_with": {"map": "random"}},
    )
    strategy: Literal["base", "rendezvous", "none"] = Field(
        "rendezvous",
        description="base: every transfer goes to the fixed base station; rendezvous: pairwise "
        "intermittent rendezvous; none: no transfers",
    )
    robots: int = Field(3, ge=1, le=10, description="number of robots (1-10)")
    connection_time: float = Field(
        400.0,
        ge=0,
        description="new data (data units) a robot gathers before it seeks a transfer; the "
        "paper's min/max are taken as 100/400",
    )
    sensing_radius: float = Field(
        3.0, gt=0, le=20, description="sensing radius in cells (Euclidean; calibrated)"
    )
    frontier: Literal["uniform", "nearest"] = Field(
        "nearest",
        description="frontier choice: nearest, or uniform at random (the literal paper)",
    )
    replan: Literal["on_known", "trip"] = Field(
        "on_known",
        description="re-plan when the target becomes known (on_known) or once per trip",
    )
    short_range: float = Field(
        2.0,
        ge=0,
        description="short-range radio link in cells (2 cells = 200 m at the paper's 100 m cells)",
    )
    long_range: float | None = Field(
        None,
        gt=0,
        description="long-range link (transfer requests) in cells; none = unlimited, the "
        "paper's assumption that requests always arrive",
    )
    hazard_costs: tuple[float, float, float, float] = Field(
        (1.0, 1.0, 1.0, 1.0),
        description="A* step cost of hazard levels 1-4 (all positive)",
        json_schema_extra={"metavar": "C1,C2,C3,C4"},
    )
    physics_hazard_costs: tuple[float, float, float, float] | None = Field(
        None,
        description="A* step cost of hazard levels 1-4 on the physics body; none: from the "
        "measured traversability (docs/physics.md)",
        json_schema_extra={"metavar": "C1,C2,C3,C4"},
    )
    metric: Literal["per_robot", "total"] = Field(
        "per_robot",
        description="movement_per_cell: moves per cell seen per robot (Table I) or in total "
        "(moves / cells, literal)",
    )
    body: Literal["grid", "physics"] = Field(
        "grid",
        description="the body that executes the brain: the paper's grid, or PyBullet rovers "
        "(same decisions)",
    )
    cell_size: float = Field(
        2.0,
        gt=0,
        le=100,
        description="physics body, and the heights any radio but paper sees on both bodies: "
        "metres per cell (docs/physics.md, docs/radio.md)",
    )
    line_of_sight: bool = Field(
        False, description="physics body: sense only cells in line of sight over the terrain"
    )
    radio: Literal["paper", "ray", "uhf", "wifi"] = Field(
        "paper",
        description="radio model of both bodies' links, on top of the ranges: paper (range "
        "only, the paper's; the physics body adds its ray per --radio-line-of-sight, as "
        "before), ray (one clear ray between the antennas), uhf (401 MHz link budget with "
        "terrain diffraction and shadowing, kilometres), wifi (2.4 GHz, a few hundred metres); "
        "docs/radio.md",
    )
    radio_power: float | None = Field(
        None,
        gt=0,
        le=1000,
        description="transmit power [W] of both radios of a link-budget radio (uhf, wifi); "
        "none: the preset's (uhf 5 W, wifi 0.1 W)",
    )
    exchange: Literal["instant", "timed"] = Field(
        "instant",
        description="instant: an exchange moves everything at once (the paper's); timed: at "
        "the short link's throughput, lasting until all has moved or the link drops, partial "
        "transfers counted unit for unit (needs radio uhf or wifi); docs/radio.md",
    )
    data_unit: float = Field(
        100_000.0,
        gt=0,
        le=1e12,
        description="bytes per data unit (a cell yields 1-4 units) for timed exchanges",
    )
    radio_line_of_sight: bool | Literal["data"] = Field(
        True,
        description='which links ask the terrain: true both, "data" only the short-range '
        "data link (requests over the long-range link by range only), false neither. With "
        "radio paper it switches the physics body's ray (the grid's paper links are range "
        "only); with any other radio it chooses where that radio's model applies, on both "
        "bodies (false is then an error: use radio paper)",
    )
    meeting: Literal["paper", "link"] = Field(
        "paper",
        description="rendezvous meeting points: paper (both partners drive to one cell, the "
        "paper's) or link (each to its own cell of a pair within the short range where the "
        "run's radio model predicts the data link up, the pair both reach soonest); "
        "docs/radio.md",
    )
    fidelity: Literal["full", "adaptive"] = Field(
        "adaptive",
        description="physics body: adaptive drives a rover kinematically on open ground away "
        "from other rovers and simulates contacts everywhere else; full simulates contacts "
        "always (docs/physics.md, Fidelity)",
    )
    max_steps: int = Field(50_000, ge=1, le=100_000_000, description="step cap")
    record_every: int = Field(10, ge=1, description="sample the time series every N steps")
    faults: list[str] = Field(
        default_factory=list,
        description="fault schedule, one spec each (repeatable: --fault SPEC): lose:ROBOT@TICK "
        "(ROBOT an id or 'any', TICK an integer or A-B drawn uniformly), dropout:P, "
        "burst:P_BAD,P_GOOD, base-down:T0-T1, stall:ROBOT@TICK+TICKS (physics body); "
        "docs/faults.md",
    )

    @field_validator("faults")
    @classmethod
    def _valid_faults(cls, value: list[str], info: ValidationInfo) -> list[str]:
        # checked here, so a sweep rejects a bad schedule before any run starts
        try:
            parse_faults(value, info.data.get("robots"), info.data.get("body"))
        except InputError as exc:
            raise ValueError(exc.message) from None
        return value

    @field_validator("radio_power")
    @classmethod
    def _power_needs_a_budget(cls, value: float | None, info: ValidationInfo) -> float | None:
        radio = info.data.get("radio", "paper")
        if value is not None and radio in ("paper", "ray"):
            raise ValueError(
                f"radio {radio} has no link budget: a transmit power needs radio uhf or wifi"
            )
        return value

    @field_validator("exchange")
    @classmethod
    def _timed_needs_a_rate(cls, value: str, info: ValidationInfo) -> str:
        radio = info.data.get("radio", "paper")
        if value == "timed" and radio in ("paper", "ray"):
            raise ValueError(
                f"radio {radio} has no throughput: timed exchanges need radio uhf or wifi"
            )
        return value

    @field_validator("radio_line_of_sight")
    @classmethod
    def _sight_and_radio(cls, value: bool | str, info: ValidationInfo) -> bool | str:
        radio = info.data.get("radio", "paper")
        if value is False and radio != "paper":
            raise ValueError(
                f"false keeps the terrain out of every link, so radio {radio} would be range "
                "only: give true (both links) or data (the data link only), or radio paper "
                "for range-only links"
            )
        return value

    # Options that would change nothing are refused, as a power for radio paper is: each would
    # only give an identical run a new key (one rule, docs/sweeps.md "Options that change
    # nothing"). A value equal to the default is never refused: it changes nothing either way.
    @field_validator("data_unit")
    @classmethod
    def _unit_needs_timed(cls, value: float, info: ValidationInfo) -> float:
        if value != 100_000.0 and info.data.get("exchange", "instant") == "instant":
            raise ValueError("a data unit's size only matters to timed exchanges (exchange timed)")
        return value

    @field_validator("meeting")
    @classmethod
    def _meetings_need_rendezvous(cls, value: str, info: ValidationInfo) -> str:
        strategy = info.data.get("strategy", "rendezvous")
        if value != "paper" and strategy != "rendezvous":
            raise ValueError(f"strategy {strategy} has no meetings: meeting link needs rendezvous")
        return value

    @field_validator("line_of_sight")
    @classmethod
    def _sight_needs_terrain(cls, value: bool, info: ValidationInfo) -> bool:
        if value and info.data.get("body", "grid") == "grid":
            raise ValueError("the grid body senses a disk: line of sight needs body physics")
        return value

    @field_validator("fidelity")
    @classmethod
    def _fidelity_needs_physics(cls, value: str, info: ValidationInfo) -> str:
        if value != "adaptive" and info.data.get("body", "grid") == "grid":
            raise ValueError("the grid body has no contacts: fidelity full needs body physics")
        return value

    def model_dump(self, **kwargs: Any) -> dict[str, Any]:
        # No faults, the paper's radio: the dump (run record, sweep run keys) stays what it
        # was before faults and radios.
        out = super().model_dump(**kwargs)
        if not self.faults:
            out.pop("faults", None)
        if self.radio == "paper":
            out.pop("radio", None)
        if self.radio_power is None:
            out.pop("radio_power", None)
        if self.exchange == "instant":
            out.pop("exchange", None)
        if self.meeting == "paper":
            out.pop("meeting", None)
        if self.data_unit == Params.model_fields["data_unit"].default:
            out.pop("data_unit", None)
        return out

    @field_validator("hazard_costs")
    @classmethod
    def _positive_costs(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if min(value) <= 0 or max(value) > MAX_COST:
            raise ValueError(f"hazard costs must be in (0, {MAX_COST:g}]")
        return value

    @field_validator("physics_hazard_costs")
    @classmethod
    def _positive_physics_costs(cls, value):
        if value is not None and (min(value) <= 0 or max(value) > MAX_COST):
            raise ValueError(f"hazard costs must be in (0, {MAX_COST:g}]")
        return value

    @field_validator("size")
    @classmethod
    def _size(cls, value: tuple[int, int]) -> tuple[int, int]:
        if min(value) < 3:
            raise ValueError("size must be at least 3x3")
        if max(value) > MAX_SIDE:
            raise ValueError(f"size must be at most {MAX_SIDE}x{MAX_SIDE}")
        return value


def build_terrain(params: Params, streams: Streams, maps: MapCache | None = None) -> TerrainMap:
    if params.map == "random":
        w, h = params.size
        return generate_rugged(streams, width=w, height=h)
    return load_cached(params.map, maps, "map")


def radio_heights(params: Params, shape: tuple[int, int]):
    """The heightfield settings a run's radio sees: the physics body's heights, or, for the
    grid body where those would not fit (the paper's 100 m cells: 10 km a side), the same field
    sampled as finely as fits, its level-5 blocks at least one sample spacing tall (walls
    stay >= 45 deg). The grid drives on none of it; only its link model reads it."""
    from marsbullet.terrain.heightfield import BLOCK_HEIGHT, MAX_VERTICES, HeightfieldConfig

    config = HeightfieldConfig(cell_size=params.cell_size)
    h, w = shape
    if params.body == "physics" or h * w * config.subcells**2 <= MAX_VERTICES:
        return config
    k = max(1, math.isqrt(MAX_VERTICES // (h * w)))
    spacing = params.cell_size / k
    return HeightfieldConfig(
        cell_size=params.cell_size, vertex_spacing=spacing, block_height=max(BLOCK_HEIGHT, spacing)
    )


def check_terrain(params: Params, terrain: TerrainMap) -> None:
    """What a run needs of its map: a passable start cell (the map centre, where the robots and
    the base station start), and for the physics body a heightfield of a size that fits."""
    sx, sy = terrain.start_cell()
    if not terrain.passable[sy, sx]:
        raise InputError(
            "map",
            f"the start cell ({sx}, {sy}) at the map centre is impassable (hazard 5): "
            "there is nothing the robots could explore",
        )
    if params.body == "physics" or params.radio != "paper":  # heights: the radio's too
        from marsbullet.terrain.heightfield import check_size

        check_size(terrain.shape, radio_heights(params, terrain.shape))


def check(params: Params, maps: MapCache | None = None) -> None:
    """The run's input checks without running (a sweep calls it for every parameter set)."""
    if params.map == "random":  # generated from the seed; only its size can be checked
        if params.body == "physics" or params.radio != "paper":
            from marsbullet.terrain.heightfield import check_size

            w, h = params.size
            check_size((h, w), radio_heights(params, (h, w)))
        return
    check_terrain(params, build_terrain(params, Streams(0), maps))


def input_files(params: Params) -> dict[str, str]:
    """Parameters naming input files (their content is part of a sweep's run key)."""
    path = map_file(params.map)
    return {} if path is None else {"map": path}


def run(
    params: Params, seed: int, hooks: Sequence[Hook] = (), physics: PhysicsConfig | None = None
) -> dict[str, Any]:
    return run_prepared(prepare(params, seed, hooks, physics=physics))


def prepare(
    params: Params,
    seed: int,
    hooks: Sequence[Hook] = (),
    goals: Goals = "brain",
    physics: PhysicsConfig | None = None,
) -> PreparedRun:
    """Terrain, brain, body and hooks of one run, ready for the episode loop.

    ``goals="policy"``: the brain plans no exploration trip by itself; a policy orders them
    (the learning environments, :mod:`marsbullet.envs`). Everything else is the same run.
    ``physics``: the physics body's settings (None: the defaults with the run's fidelity; the
    speed benchmark times one lever at a time with it)."""
    seed = check_seed(seed)  # the Python API too: a bool is no seed, numpy ints become int
    from marsbullet.episode.loop import check_run_inputs

    params, hooks = check_run_inputs(params, Params, hooks)  # named errors, not deep ones
    streams = Streams(seed)
    terrain = build_terrain(params, streams)
    check_terrain(params, terrain)
    h, w = terrain.shape
    sx, sy = terrain.start_cell()
    start = sy * w + sx
    passable = terrain.passable

    resources = ExitStack()
    if params.body == "grid":
        links = None
        if params.radio != "paper":
            from marsbullet.terrain.link import radio_heightfield

            # the heights the physics body would drive on, so both bodies' links agree
            heights = radio_heightfield(terrain, radio_heights(params, terrain.shape))
            links = _link_model(params, heights, streams)
        body = GridExplorationBody(
            (h, w),
            params.robots,
            start,
            params.sensing_radius,
            params.short_range,
            _finite_or_none(params.long_range),
            links,
            _model_links(params),
        )

        def extra(brain: ExplorationBrain, body: GridExplorationBody = body) -> dict[str, Any]:
            # the moves' length in cells (diagonals sqrt 2): compare with physics moves, and
            # per cell seen in Table I's per-robot reading (physics: distance / cell size)
            per_cell = moves_metrics(brain, body.path_length)["moves_per_cell_per_robot"]
            return {
                "path_length_cells": round(sum(body.path_length), 3),
                "path_per_cell": round(per_cell, 6),
            }

        plan_model = links if _model_links(params)[0] else None
    else:
        body, extra = _physics_body(params, terrain, seed, resources, streams, physics)
        plan_model = body.links
        if plan_model is None and params.radio_line_of_sight and params.meeting == "link":
            # the physics body's own ray is PyBullet's; planning predicts it with the model's
            # ray over the same heights (they agree on 98.7-99.9 % of pairs, docs/radio.md)
            plan_model = link_model(body.world.heightfield, "ray", streams)
    # the body's own cost map (physics: its traversability), else the run's hazard costs
    body_costs = body.cost_map()
    keep_out = None
    if body_costs is None:
        costs = np.ones(terrain.hazard.size)
        flat_hazard = terrain.hazard.reshape(-1)
        for level, c in enumerate(params.hazard_costs, start=1):
            costs[flat_hazard == level] = c
        costs[flat_hazard == IMPASSABLE] = math.inf
    else:
        costs, keep_out = body_costs

    config = ExplorationConfig(
        strategy=params.strategy,
        connection_time=params.connection_time,
        frontier=params.frontier,
        replan=params.replan,
        meeting_pair=params.body == "physics",  # a rover fills a cell: meet on two cells
        meeting=params.meeting,
        meeting_range=params.short_range,
        goals=goals,
        **_timing(params, body),
    )
    cell_values = 1 + streams.rng("data_gain").integers(0, 4, size=h * w)  # 1 + randint(0, 3)
    rngs = [streams.rng("frontier", k) for k in range(params.robots)]
    kernels = KERNELS[params.body]
    # accessible: the grid's (hazard 5 only), so both bodies count the same cells (the physics
    # body's keep-out cells are counted apart, ExplorationBrain.unreachable_cells)
    open_ground = np.where(passable.reshape(-1), 1.0, math.inf)
    accessible = Planner(passable.shape, open_ground, kernels).reachable(
        start, passable.reshape(-1)
    )
    brain = ExplorationBrain(
        passable,
        costs,
        params.robots,
        start,
        config,
        cell_values,
        rngs,
        accessible,
        kernels,
        keep_out=keep_out,
        meeting_link=planned_link(plan_model, w, params.short_range)
        if params.meeting == "link"
        else None,
    )
    hooks = list(hooks)
    if params.faults:
        hooks = [*hooks, FaultHook(parse_faults(params.faults), streams, params.robots)]
    episode = ExplorationEpisode(brain, body, terrain)
    recorder = ExplorationRecorder(params.record_every)
    events = EventLog()

    def record(outcome: Outcome) -> dict[str, Any]:
        rec = recorder.record(episode)
        rec["events"] = events.to_json()
        if extra is not None:
            rec.update(extra(brain))
        metric = (
            "moves_per_cell_per_robot" if params.metric == "per_robot" else "moves_per_cell_total"
        )
        return {
            "command": "explore",
            "seed": seed,
            "params": params.model_dump(mode="json"),
            "map_name": terrain.name,
            "movement_per_cell": rec[metric],
            **rec,
            **_fault_record(params, brain, hooks),
            # timed exchanges only: a paper record keeps its keys
            **({"transfers": brain.transfer_stats()} if params.exchange == "timed" else {}),
        }

    return PreparedRun(
        episode, [recorder, events, *hooks], params.max_steps, recorder, record, resources
    )


def _timing(params: Params, body) -> dict[str, Any]:
    """The brain's timed-exchange settings (none: the paper's instantaneous exchange)."""
    if params.exchange != "timed":
        return {}
    from marsbullet.bodies.physics.config import CONTROL_PERIOD
    from marsbullet.bodies.physics.control import MAX_SPEED

    world = getattr(body, "world", None)
    if world is not None:  # the physics body: its own tick
        tick = body.substeps_per_tick * world.config.control_period
    else:  # the grid: the physics body's tick at the same cell size
        tick = max(1, round(params.cell_size / MAX_SPEED / CONTROL_PERIOD)) * CONTROL_PERIOD
    return {"timed_exchanges": True, "tick_seconds": tick, "unit_bytes": params.data_unit}


def _fault_record(params: Params, brain: ExplorationBrain, hooks: Sequence[Hook]) -> dict:
    """The fault keys every record has (0 / [] without faults)."""
    fault = next((h for h in hooks if isinstance(h, FaultHook)), None)
    return {
        "faults": list(params.faults),
        **brain.loss_stats(),
        "dropped_links": 0 if fault is None else fault.dropped_links,
        "stall_reason": brain.stall_reason() if brain.stalled else "",
    }


def _link_model(params: Params, heights, streams: Streams):
    """The run's link model (the same on both bodies for the same seed and heights)."""
    return link_model(heights, params.radio, streams, params.radio_power)


def planned_link(model: LinkModel | None, width: int, reach: float) -> Callable[[int, int], bool]:
    """The data link between rovers on cells a and b as a meeting plan predicts it: within
    ``reach`` cells and, with a model, up in it (the body's own decision for the same cells on
    the grid and, for link-budget radios, on physics). One function for both bodies."""

    def up(a: int, b: int) -> bool:
        if math.hypot(a % width - b % width, a // width - b // width) > reach + 1e-9:
            return False
        return a == b or model is None or model.up(SHORT, 2 * a, 2 * b)

    return up


def _model_links(params: Params) -> tuple[bool, bool]:
    """(short, long): which links the radio's model decides (the others: range only)."""
    sight = params.radio_line_of_sight
    return (bool(sight), sight is True)


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else value


def _physics_body(params, terrain, seed, resources: ExitStack, streams: Streams, physics=None):
    """The same brain on PyBullet rovers (imports PyBullet only when asked for): the body, and
    the physics figures the record adds given the brain (read while the world is open)."""
    import dataclasses
    import time

    from marsbullet.bodies.physics.config import PhysicsConfig
    from marsbullet.bodies.physics.control import FELL, TIPPED
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    t0 = time.perf_counter()
    own_peak = reset_peak()  # this run's peak, not the sweep worker's over its earlier runs
    world = resources.enter_context(
        PhysicsWorld(
            terrain,
            dataclasses.replace(physics or PhysicsConfig(), fidelity=params.fidelity),
            seed=seed,
            heightfield=HeightfieldConfig(cell_size=params.cell_size),
        )
    )
    body = PhysicsExplorationBody(
        world,
        params.robots,
        terrain.start_cell(),
        params.sensing_radius,
        params.short_range,
        _finite_or_none(params.long_range),
        params.line_of_sight,
        params.radio_line_of_sight,
        params.physics_hazard_costs,
        # ray: PyBullet's own ray (rayTestBatch), as radio_line_of_sight always did
        links=None if params.radio == "ray" else _link_model(params, world.heightfield, streams),
    )

    def extra(brain: ExplorationBrain) -> dict[str, Any]:
        stats = brain.stats()
        moves = moves_metrics(brain, [round(m, 3) for m in body.moves()])
        return {
            # a move is distance / cell size, as on the grid; the cell-boundary crossings the
            # brain counted (wobble across an edge counts each time) are kept apart
            **moves,
            # path length in cell sizes per cell seen, the grid's path_per_cell
            "path_per_cell": round(moves["moves_per_cell_per_robot"], 6),
            "cell_crossings": sum(r.moves for r in brain.robots),
            "sim_time": round(world.time, 3),
            "tipped": sum(r.status == TIPPED for r in body.rovers),
            "fell_through_terrain": sum(r.status == FELL for r in body.rovers),
            "lost_rovers": body.losses(brain.stranded),
            "blocked_events": stats["blocked_events"],
            "yielded_events": stats["yielded_events"],
            "refused_passes": body.refused_passes,
            "detours": body.detours,
            "lost_unique_data": brain.lost_unique_data(),
            "distance_driven": round(sum(r.distance for r in body.rovers), 3),
            # share of the rovers' driving time moved kinematically (fidelity adaptive)
            "kinematic_share": _kinematic_share(body.rovers),
            "timing": {
                "wall_s": round(time.perf_counter() - t0, 3),
                # the run's own peak ("run"), or the process's so far where the platform
                # cannot reset it ("process": a sweep worker's over its earlier runs too)
                "peak_rss_mb": round(peak_mb(), 1),
                "peak_rss_of": "run" if own_peak else "process",
                # rover-periods per simulated state and seconds per part (bodies/physics/cost.py)
                "cost": world.cost.as_dict(),
            },
        }

    return body, extra


def cost(params: dict[str, Any]) -> float:
    """Relative run-time estimate for a sweep's longest-first order (not a prediction in
    seconds): physics runs cost ~1000x grid runs per cell; on the full-scale rugged map the
    base-station runs took ~2.4x the rendezvous runs, and each extra rover ~+15 %
    (docs/physics.md, the full-scale table)."""
    w, h = params.get("size") or (100, 100)
    per_cell = 1000.0 if params.get("body") == "physics" else 1.0
    strategy = 2.4 if params.get("strategy") == "base" else 1.0
    return w * h * per_cell * strategy * (1.0 + 0.15 * (int(params.get("robots", 1)) - 1))


def _kinematic_share(rovers) -> float:
    driving = sum(r.kinematic_time + r.full_drive_time for r in rovers)
    return round(sum(r.kinematic_time for r in rovers) / driving, 4) if driving else 0.0


def summary(record: dict[str, Any]) -> str:
    """One human line about a run record (what ``marsbullet explore`` prints without --json)."""
    p = record["params"]
    return (
        f"{p['strategy']} x{p['robots']} on {record['map_name']}: "
        f"{'completed' if record['completed'] else 'NOT completed'} in {record['steps']} steps, "
        f"{record['moves']} moves, {record['cells_seen']} cells seen "
        f"({record['accessible_cells']} accessible), "
        f"moves per cell seen {record['movement_per_cell']:.3f}, "
        f"{record['exchanges']} exchanges, {100 * record['transfer_share']:.0f}% of moves "
        "travelling to transfers"
    )
