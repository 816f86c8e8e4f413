"""Physics body for the exploration mission (implements ``ExplorationBody``).

The supervisor maps the brain's grid plans onto wheel control and reports back what the rovers
physically did:

* brain path (cells) -> :meth:`Rover.follow` over the next few cell centres (pure pursuit);
* the rover's real pose entering a new cell -> ``brain.entered`` with the cells in view of its
  real position (optionally only those in line of sight over the terrain);
* stuck (no progress, or the tilt fault protection stopped it) -> ``brain.blocked`` (the brain
  retries the cell later), and the rover backs out along its own track; tipped over (or fell
  through the terrain, a simulation error) -> ``brain.lost``: the robot, and the data only it
  held, are gone, and the record says why (:meth:`PhysicsExplorationBody.losses`);
* every manoeuvre the supervisor adds to the brain's path is hazard-checked before it is
  driven: reversing and backing off follow the rover's own recorded track (ground it has
  crossed), a passing side-shift only goes onto ground the traversability map allows;
* another rover in the way is not a terrain fact -> ``brain.yielded``: the traffic rule in
  :meth:`PhysicsExplorationBody._traffic` (wait behind it, or pass it) and a rover stuck
  against another rover report YIELDED, never BLOCKED;
* links: both radios need range and line of sight between antenna links (raycasts on the
  heightfield the wheels drive on); ranges are the grid's, in cells, times the cell size, so the
  two bodies compare like for like. With a link model (radio uhf or wifi) the model replaces
  the ray: a link in range is up if the model says so for the two rovers' cells, exactly as on
  the grid body (:mod:`marsbullet.terrain.link`, docs/radio.md).

One brain tick is the time a rover needs to cross a cell at cruise speed, so the brain's
tick-based settings (retry interval, meeting deadlines) and the ``steps`` metric keep their
meaning across bodies.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Sequence
from typing import Literal

import numpy as np

from marsbullet.bodies.physics.control import (
    ARRIVED,
    DRIVING,
    IDLE,
    RECOVER_DISTANCE,
    RECOVER_SPEED,
    RECOVER_TIME,
    STUCK,
)
from marsbullet.bodies.physics.radio import LONG_RANGE, SHORT_RANGE, RadioSpec
from marsbullet.bodies.physics.traversability import crossing_terms
from marsbullet.bodies.physics.world import PhysicsWorld
from marsbullet.brain.exploration.body import BASE, BodyReport, Report
from marsbullet.terrain.link import LONG, SHORT, LinkModel

LOOKAHEAD_CELLS = 3  # cell centres handed to the follower at once: smooth pure pursuit
# Traffic between rovers (docs/physics.md, "Rovers meeting rovers"); centre distances [m].
YIELD_GAP = 1.2  # another rover this close and ahead (within AHEAD of the heading): give way
AHEAD = math.radians(60.0)
BEHIND = math.radians(100.0)  # hysteresis: a rover in the way counts as gone once behind this
PASS_SEPARATION = 0.75  # lateral centre distance kept when passing (rover ~0.55 m wide)
PASS_LEAD = 0.4  # [m] ahead of the rover, its path is already shifted aside
PASS_CLEAR = 2.0  # a passed rover this far away (or behind): back on the plain path
CONTACT_GAP = 1.0  # stuck with another rover this close: it was the rover, not the terrain
SIDE = math.radians(120.0)  # ... ahead of it or beside it (one behind did not stop it)
# A rover the terrain stopped remembers where (its last STUCK_MEMORY spots): a re-drive whose
# first stretch passes within STUCK_CLEARANCE of one goes round it, DETOUR_OFFSET to the side
# on drivable ground. Re-driving the same line from the end of the recovery failed the same
# way every time (the lone base-station rover at cell (92, 12) of the canonical map: its
# caster dropped into one dip on that line; 0.4 m to the side it drove out).
STUCK_MEMORY = 4
STUCK_CLEARANCE = 0.5  # [m]
DETOUR_OFFSET = 0.9  # [m]: a footprint diameter beside the spot
MAX_WAIT = 20.0  # [s] waiting longer than this (a circle of waiting rovers): pass instead
BACK_GAP = 0.9  # a waiting rover closer than this backs off (room for the other to turn)
BACK_SPEED = 0.1  # [m/s]
BACK_TIME = 6.0  # [s] at most, then it holds
PASS_CHECK_STEP = 0.25  # [m] spacing of the points a passing side-shift is checked at
# No room to pass (the side-shift would go onto keep-out ground): the higher id backs off this
# far along its track to make room, and neither tries to pass again for PASS_RETRY
MAKE_ROOM = 1.5  # [m]
PASS_RETRY = 5.0  # [s]
# A rover the terrain stopped, with another rover right behind it, cannot back out: the one
# behind makes room first (backs off ROOM_DISTANCE along its own track and holds), the stopped
# rover waits up to ROOM_WAIT for its rear to clear, then backs out. Without it the stopped
# rover drove forward again and again from the same pocket, giving up every way out, while the
# rover behind waited for it (cell (92, 12) of the rugged map, rendezvous runs: stranded).
ROOM_DISTANCE = RECOVER_DISTANCE + YIELD_GAP  # [m]
ROOM_WAIT = 30.0  # [s]
TILT_SAMPLE = 0.5  # [s] spacing of the tilt history in a lost rover's record
# Robots land on distinct cells of the cleared 5 x 5 landing site (a rover fills a cell).
SPAWN_OFFSETS = [
    (dx, dy)
    for r in (0, 1, 2)
    for dx in range(-r, r + 1)
    for dy in range(-r, r + 1)
    if max(abs(dx), abs(dy)) == r
]


class PhysicsExplorationBody:
    """Positions, sensing and links of ``n_robots`` PyBullet rovers for the exploration brain."""

    def __init__(
        self,
        world: PhysicsWorld,
        n_robots: int,
        start_cell: tuple[int, int],
        sensing_radius: float,
        short_range_cells: float,
        long_range_cells: float | None,
        line_of_sight: bool = False,
        radio_line_of_sight: bool | Literal["data"] = True,
        level_costs: Sequence[float] | None = None,
        links: LinkModel | None = None,
    ) -> None:
        if n_robots > len(SPAWN_OFFSETS):
            raise ValueError(f"at most {len(SPAWN_OFFSETS)} rovers fit on the landing site")
        self.world = world
        self.width = world.frame.width
        # planner cost per hazard level 1-4 (None: the calibrated table, traversability.py)
        self.level_costs = None if level_costs is None else tuple(level_costs)
        s = world.frame.cell_size
        self.sensing_radius = sensing_radius
        self.line_of_sight = line_of_sight
        # True: both radios need line of sight; "data": only the short-range data link does
        # (requests over the long-range link need range only, as on the grid); False: neither
        self.radio_line_of_sight = radio_line_of_sight
        # a link model decides the links radio_line_of_sight gives the terrain, not the ray
        self.links = links
        sx, sy = start_cell
        self.rovers = [world.add_rover((sx + dx, sy + dy)) for dx, dy in SPAWN_OFFSETS[:n_robots]]
        self.base = world.add_station(start_cell)
        self._pass_through_base()
        self.short = RadioSpec(
            "short", range=max(short_range_cells, 0.5) * s, bandwidth=SHORT_RANGE.bandwidth
        )
        unlimited = long_range_cells is None or not math.isfinite(long_range_cells)
        long_m = 1e9 if unlimited else long_range_cells * s
        self.long = RadioSpec("long", range=long_m, bandwidth=LONG_RANGE.bandwidth)
        speed = self.rovers[0].limits.max_speed
        # control periods per brain tick: the time to cross one cell at cruise speed
        self.substeps_per_tick = max(1, round(s / speed / world.config.control_period))
        self.n_robots = n_robots
        self.base_cell = start_cell[1] * self.width + start_cell[0]
        self.cells = [self._cell(k) for k in range(n_robots)]
        self._sent: list[tuple[int, ...] | None] = [None] * n_robots
        self._halted = [False] * n_robots
        self._substep = 0  # control periods run so far
        self._stalled_until = [0] * n_robots  # substep a stalled motor turns again (faults)
        # traffic state per rover: None (plain path), ("wait", other, since), ("pass", other,
        # side), ("room", other, until, backed): backing off for a stopped rover behind it
        self._traffic: list[tuple | None] = [None] * n_robots
        self._plan: list[tuple[int, ...]] = [()] * n_robots  # the cells last commanded
        # backing out along its track after getting stuck: True while it does
        self._recover = [False] * n_robots
        # stopped by the terrain with a rover behind: the time it gives up waiting for room
        self._awaiting: list[float | None] = [None] * n_robots
        # why each rover left the mission (losses()), filled when it does
        self._lost: dict[int, dict] = {}
        self.refused_passes = 0  # side-shifts refused on keep-out ground (both sides)
        self._stuck_at: list[list[tuple[float, float]]] = [[] for _ in range(n_robots)]
        self.detours = 0  # re-drives sent round a spot where the terrain stopped the rover

    def _pass_through_base(self) -> None:
        """Rovers do not collide with the base station's mast: on the grid the base shares its
        cell with passing robots, and routes to the base end on its cell."""
        for rover in self.rovers:
            self.world.disable_contacts(self.base.body, rover.body)

    # ------------------------------------------------------------------ LinkOracle
    def _cell(self, k: int) -> int:
        x, y = self.rovers[k].cell
        return y * self.width + x

    def position(self, k: int) -> int:
        return self.base_cell if k == BASE else self.cells[k]

    def _node(self, k: int):
        return self.base if k == BASE else self.rovers[k]

    def short_link(self, a: int, b: int) -> bool:
        return self._link(a, b, self.short)

    def long_link(self, a: int, b: int) -> bool:
        return self._link(a, b, self.long)

    def endpoint(self, k: int) -> int:
        """Rover k's (or the base's) antenna as a link-model endpoint: its cell, as the grid's."""
        return 2 * self.base_cell + 1 if k == BASE else 2 * self.cells[k]

    def _link(self, a: int, b: int, radio: RadioSpec) -> bool:
        t0 = time.perf_counter()
        up = self._link_state(a, b, radio)
        self.world.cost.seconds["links"] += time.perf_counter() - t0
        return up

    def _link_state(self, a: int, b: int, radio: RadioSpec) -> bool:
        na, nb = self._node(a), self._node(b)
        sight = self.radio_line_of_sight
        if (radio is self.short) if sight == "data" else sight:
            if self.links is None:
                return self.world.link_up(na, nb, radio)
            if math.dist(na.antenna_position(), nb.antenna_position()) > radio.range:
                return False
            which = SHORT if radio is self.short else LONG
            return self.links.up(which, self.endpoint(a), self.endpoint(b))
        return math.dist(na.antenna_position(), nb.antenna_position()) <= radio.range

    def short_rate(self, a: int, b: int) -> float:
        """[bytes/s] the short link carries between a and b (the link model's throughput for
        their cells, as on the grid)."""
        if self.links is None:
            raise RuntimeError("this radio has no throughput: exchanges are instant")
        return self.links.throughput(SHORT, self.endpoint(a), self.endpoint(b)) / 8.0

    def sensed(self, k: int) -> np.ndarray:
        t0 = time.perf_counter()
        cells = self.world.cells_in_view(self.rovers[k], self.sensing_radius, self.line_of_sight)
        out = (cells[:, 1] * self.width + cells[:, 0]).astype(np.int64)
        self.world.cost.seconds["sensing"] += time.perf_counter() - t0
        return out

    # ------------------------------------------------------------------ ExplorationBody
    def start(self) -> None:
        """Let the rovers settle on the ground, then read their cells."""
        self.world.settle(1.0)
        self.cells = [self._cell(k) for k in range(self.n_robots)]

    def command(self, k: int, path: Sequence[int]) -> None:
        """Hand the rover the next cells of its brain path (only when the plan changed)."""
        if self._halted[k] or self._substep < self._stalled_until[k]:
            return
        ahead = tuple(itertools.islice(path, LOOKAHEAD_CELLS))
        self._plan[k] = ahead
        if self._recover[k] or self._awaiting[k] is not None or self._making_room(k):
            return  # backing out (or about to, or making room): the plan starts once done
        rover = self.rovers[k]
        state = self._traffic[k]
        waiting = state is not None and state[0] == "wait"
        if ahead == self._sent[k] and (waiting or rover.status not in (ARRIVED, IDLE)):
            return
        if not ahead:
            self._traffic[k] = None
            last = self._sent[k]
            if last and last[-1] == self.cells[k] and rover.status == DRIVING:
                # The plan ran out as the rover entered its last cell: finish the move at the
                # cell's centre, where a grid move ends. Stopping on the cell's edge left two
                # rovers meeting on neighbouring cells up to 5.5 m apart, beyond the 4 m
                # short-range link, so the meeting aborted at its deadline.
                self._sent[k] = last[-1:]
                return
            self._sent[k] = ahead
            rover.stop()
            return
        self._sent[k] = ahead
        if waiting:
            return  # the new plan starts once the way is clear
        self._follow(k, state[2] if state is not None else 0.0)

    def _path(self, k: int, side: float) -> list[tuple[float, float]]:
        """The sent cells' centres, shifted ``side`` metres to the right (passing a rover), or
        round a spot where the terrain stopped this rover before (:meth:`_detour`)."""
        ahead = self._sent[k] or ()
        pts = self.world.cells_to_world([(c % self.width, c // self.width) for c in ahead])
        if not side:
            return self._detour(k, pts)
        rover = self.rovers[k]
        px, py = rover.pose.x, rover.pose.y
        shifted = []
        for x, y in pts:
            dx, dy = x - px, y - py
            norm = math.hypot(dx, dy) or 1.0
            if not shifted and norm > PASS_LEAD:
                # step aside within PASS_LEAD: shifting only the cell centres (2 m apart) cut
                # the first stretch diagonally, and the rover reached the other one's side
                # barely moved over (and drove into it)
                f = PASS_LEAD / norm
                shifted.append((px + f * dx + side * dy / norm, py + f * dy - side * dx / norm))
            shifted.append((x + side * dy / norm, y - side * dx / norm))
            px, py = x, y
        return shifted

    def _detour(self, k: int, pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """``pts`` with a waypoint beside the first remembered stuck spot the stretch from the
        rover to the first point passes within STUCK_CLEARANCE of: DETOUR_OFFSET to the left or
        right of the spot (the first of the two on drivable ground); unchanged if neither is."""
        spots = self._stuck_at[k]
        if not spots or not pts:
            return pts
        rover = self.rovers[k]
        ax, ay = rover.pose.x, rover.pose.y
        bx, by = pts[0]
        dx, dy = bx - ax, by - ay
        length = math.hypot(dx, dy)
        if length < 1e-6:
            return pts
        ux, uy = dx / length, dy / length
        for sx, sy in spots:
            along = (sx - ax) * ux + (sy - ay) * uy
            if not 0.0 < along < length:
                continue
            if abs((sx - ax) * uy - (sy - ay) * ux) > STUCK_CLEARANCE:
                continue
            for sign in (1.0, -1.0):  # left of the stretch, then right
                wx, wy = sx - sign * DETOUR_OFFSET * uy, sy + sign * DETOUR_OFFSET * ux
                if not self.world.keep_out_at(wx, wy):
                    self.detours += 1
                    return [(wx, wy), *pts]
            return pts
        return pts

    def _follow(self, k: int, side: float) -> None:
        """Follow the sent cells, shifted ``side`` metres to the right (passing a rover)."""
        self.rovers[k].follow(self._path(k, side))

    def advance(self) -> list[BodyReport]:
        """One control period of physics; report cell entries, stuck and tipped rovers."""
        self.world.step()
        t0 = time.perf_counter()
        reports = self._supervise()
        self.world.cost.seconds["supervisor"] += time.perf_counter() - t0
        return reports

    def _supervise(self) -> list[BodyReport]:
        """What the period's physics did, as the brain's reports; the traffic rules."""
        self._substep += 1
        reports = []
        for k, rover in enumerate(self.rovers):
            if self._halted[k]:
                continue
            if rover.out:
                self._lost[k] = self._loss(k, str(rover.status))
                reports.append(BodyReport(Report.LOST, k, self.cells[k]))
                continue
            cell = self._cell(k)
            if cell != self.cells[k]:
                self.cells[k] = cell
                reports.append(BodyReport(Report.ENTERED, k, cell))
            elif rover.status == STUCK and self._making_room(k):
                # stopped while backing off for a rover the terrain stopped: not a fact about
                # the cell ahead; it holds where it is until that rover is out
                other = self._traffic[k][1]
                reports.append(BodyReport(Report.YIELDED, k, self.cells[other]))
                rover.stop()
                self._traffic[k] = (*self._traffic[k][:3], True)
                continue
            elif rover.status == STUCK:
                # the ground tilts it, whoever is near (also while recovering). A rover in
                # contact ahead or beside it stopped it; one right behind did not (the terrain
                # did): that one makes room below
                terrain = (rover.fault or "").startswith("tilt limit")
                near = None if terrain else self._nearest(k, CONTACT_GAP, cone=SIDE)
                kind = Report.BLOCKED if near is None else Report.YIELDED
                reports.append(BodyReport(kind, k, cell if near is None else self.cells[near]))
                recovering = self._recover[k]
                rover.stop()
                self._recover[k] = False
                self._sent[k] = None  # re-issue whatever the brain plans next
                self._traffic[k] = None
                if near is None and not recovering:  # the terrain stopped it: back out first
                    self._stuck_at[k] = [*self._stuck_at[k], rover.pose.xy][-STUCK_MEMORY:]
                    rear = self._behind(k)
                    if rear is None:
                        self._recover[k] = self._reverse(k, RECOVER_DISTANCE, RECOVER_SPEED)
                    else:  # a rover right behind: it makes room, this one waits for it
                        self._awaiting[k] = self.world.time + ROOM_WAIT
                        self._make_room(rear, k)
                elif near is not None and k > near:
                    # two rovers pushing against each other: the higher id backs off and waits
                    self._sent[k] = tuple(itertools.islice(self._plan[k], LOOKAHEAD_CELLS))
                    self._traffic[k] = ("wait", near, self.world.time)
                continue
            if self._awaiting[k] is not None:
                self._await_room(k)
                continue
            if self._recover[k]:
                self._backing_out(k)
                continue
            report = self._traffic_rule(k)
            if report is not None:
                reports.append(report)
        return reports

    def _reverse(
        self, k: int, distance: float, speed: float, timeout: float = RECOVER_TIME
    ) -> bool:
        """Start reversing rover k along its own track, unless a rover stands behind it."""
        if self._behind(k) is not None:
            return False
        return self.rovers[k].recover(distance, speed, timeout)

    def _make_room(self, j: int, k: int) -> None:
        """Rover j, right behind rover k that the terrain stopped, backs off ROOM_DISTANCE along
        its own track and holds until k has backed out (or ROOM_WAIT has passed)."""
        if self._recover[j] or self._awaiting[j] is not None or not self._active(j):
            return
        if self._making_room(j):
            return
        self._traffic[j] = ("room", k, self.world.time + ROOM_WAIT, False)
        self._room(j)

    def _making_room(self, j: int) -> bool:
        state = self._traffic[j]
        return state is not None and state[0] == "room"

    def _room(self, j: int) -> None:
        """One period of rover j making room (:meth:`_make_room`): start backing off once
        nothing stands behind it (a rover there is asked to make room in turn), then hold."""
        rover, (_, k, until, backed) = self.rovers[j], self._traffic[j]
        # Held until k has backed out and driven on (released at once, j stood in its way
        # again), or k drives towards j (the traffic rule sorts that meeting out).
        busy = self._awaiting[k] is not None or self._recover[k]
        away = self._dist(j, k) > ROOM_DISTANCE + YIELD_GAP
        towards = self.rovers[k].status == DRIVING and self._ahead(k, j)
        if self.world.time >= until or not self._active(k) or (not busy and (away or towards)):
            self._traffic[j] = None  # k is out of the pocket (or gave up): the brain's plan
            self._sent[j] = None
            self.command(j, self._plan[j])
            return
        if self._substep < self._stalled_until[j]:
            return  # a stalled motor (fault injection): it backs off once it turns again
        behind = self._behind(j)
        if rover.reversing and rover.status == DRIVING:
            if behind is None:
                return
            rover.stop()  # a rover behind it now: it makes room in turn, then j backs on
            self._traffic[j] = ("room", k, until, False)
            backed = False
        if not backed:
            speed = RECOVER_SPEED
            if self._reverse(j, ROOM_DISTANCE, speed, ROOM_DISTANCE / speed + 2.0):
                self._traffic[j] = ("room", k, until, True)
                return
            if behind is not None:
                self._make_room(behind, j)
            else:  # no track to back along: it holds where it is
                self._traffic[j] = ("room", k, until, True)
        rover.stop()

    def _behind(self, k: int) -> int | None:
        """The nearest rover right behind k (within YIELD_GAP, in its rear cone): one in the way
        of a reverse."""
        return self._nearest(k, YIELD_GAP, cone=AHEAD, rear=True)

    def _await_room(self, k: int) -> None:
        """Rover k, stopped by the terrain, waits for the rover behind it to make room, then
        backs out; after ROOM_WAIT it drives the brain's plan again without backing out."""
        if self._reverse(k, RECOVER_DISTANCE, RECOVER_SPEED):
            self._awaiting[k] = None
            self._recover[k] = True
        elif self.world.time >= self._awaiting[k] or self._behind(k) is None:
            # waited long enough, or nothing behind and still no track to back along
            self._awaiting[k] = None
            self._sent[k] = None
            self.command(k, self._plan[k])

    def _backing_out(self, k: int) -> None:
        """Reverse along the track until RECOVER_DISTANCE (or RECOVER_TIME, or a rover behind
        it), then drive the brain's current plan again."""
        rover = self.rovers[k]
        behind = self._behind(k) is not None
        if rover.reversing and rover.status == DRIVING and not behind:
            return
        self._recover[k] = False
        rover.stop()
        self._sent[k] = None
        self.command(k, self._plan[k])

    def stall(self, k: int, ticks: int) -> None:
        """Fault injection: the wheels stop for ``ticks`` brain ticks (a stuck motor); then the
        rover takes up whatever the brain plans. Not reported as blocked: the terrain is fine."""
        self._stalled_until[k] = self._substep + ticks * self.substeps_per_tick
        self._recover[k] = False
        self._awaiting[k] = None
        if self._making_room(k):  # it backs off once the motor turns again
            self._traffic[k] = (*self._traffic[k][:3], False)
        self.rovers[k].stop()
        self._sent[k] = None

    def cost_map(self) -> tuple[np.ndarray, np.ndarray]:
        """The rovers' traversability map per cell: expected crossing time, keep-out."""
        trav = self.world.traversability
        if self.level_costs is not None:  # the run's own cost per level (no failure term)
            crossing = tuple((c, 0.0) for c in self.level_costs)
        else:  # the measured cost table, handed to the terrain's map as data
            crossing = crossing_terms()
        trav = dataclasses.replace(trav, crossing=crossing)
        return trav.cell_costs(), trav.keep_out.reshape(-1)

    def moves(self) -> list[float]:
        """Distance each rover drove, in cells: what a grid move is (the cell-boundary
        crossings the brain counted are recorded as ``cell_crossings``)."""
        s = self.world.frame.cell_size
        return [r.distance / s for r in self.rovers]

    # ------------------------------------------------------------------ traffic
    def _active(self, j: int) -> bool:
        return not self._halted[j] and not self.rovers[j].out

    def _ahead(self, k: int, j: int, cone: float = AHEAD) -> bool:
        """Rover j lies within ``cone`` of rover k's heading."""
        a, b = self.rovers[k].pose, self.rovers[j].pose
        bearing = math.atan2(b.y - a.y, b.x - a.x) - a.yaw
        return abs(math.atan2(math.sin(bearing), math.cos(bearing))) < cone

    def _gone(self, k: int, j: int, gap: float) -> bool:
        """Rover j no longer in k's way: halted, beyond ``gap`` or behind (wider than AHEAD, so
        a rover turning on the spot does not flap between waiting and driving)."""
        return not self._active(j) or self._dist(k, j) > gap or not self._ahead(k, j, BEHIND)

    def _dist(self, k: int, j: int) -> float:
        a, b = self.rovers[k].pose, self.rovers[j].pose
        return math.hypot(b.x - a.x, b.y - a.y)

    def _nearest(
        self,
        k: int,
        gap: float,
        ahead_only: bool = True,
        cone: float = AHEAD,
        rear: bool = False,
    ) -> int | None:
        """The nearest active rover within ``gap`` metres of k: within ``cone`` of its heading
        (``ahead_only``), or of its tail (``rear``, e.g. before backing up), or anywhere."""
        best, best_d = None, gap
        for j in range(self.n_robots):
            if j == k or not self._active(j):
                continue
            d = self._dist(k, j)
            if d >= best_d:
                continue
            if rear:
                if self._ahead(k, j, math.pi - cone):
                    continue
            elif ahead_only and not self._ahead(k, j, cone):
                continue
            best, best_d = j, d
        return best

    def _moving(self, j: int) -> bool:
        state = self._traffic[j]
        return self.rovers[j].status == DRIVING and (state is None or state[0] == "pass")

    def _traffic_rule(self, k: int) -> BodyReport | None:
        """Give way to a rover ahead: wait behind a moving one (in a head-on meeting or a
        crossing, the higher id waits), pass a standing one (or after MAX_WAIT) on the side
        away from it. Reports YIELDED when the rover starts to wait or to pass."""
        rover, state = self.rovers[k], self._traffic[k]
        if self._making_room(k):
            self._room(k)
            return None
        if not self._sent[k]:
            return None
        if state is not None and state[0] == "pass":
            if self._gone(k, state[1], PASS_CLEAR):
                self._traffic[k] = None
                self._follow(k, 0.0)
            return None
        if state is None and rover.status != DRIVING:
            return None
        if state is not None:  # waiting for rover j
            j, since = state[1], state[2]
            if self._gone(k, j, YIELD_GAP + 0.3):
                self._traffic[k] = None
                self._follow(k, 0.0)
                return None
            waited = self.world.time - since
            if rover.reversing and rover.status == DRIVING:
                pass  # backing off along its track (room for the other to turn)
            elif self._dist(k, j) < BACK_GAP and waited < BACK_TIME:
                if not self._reverse(k, BACK_GAP - self._dist(k, j) + 0.1, BACK_SPEED):
                    rover.stop()  # no track behind it, or a rover there: hold
            else:
                rover.stop()
            if self._moving(j) and waited < MAX_WAIT:
                return None  # j stopping too, or waiting too long: pass it instead
            if len(state) > 3 and waited < PASS_RETRY:
                return None  # no room to pass a moment ago: give the other time to move
        else:
            j = self._nearest(k, YIELD_GAP)
            if j is None:
                return None
        must_wait = self._moving(j) and (not self._ahead(j, k) or k > j)
        if state is None and must_wait:
            self._traffic[k] = ("wait", j, self.world.time)
            rover.stop()
            return BodyReport(Report.YIELDED, k, self.cells[j])
        side = self._pass_side(k, j)
        if side and not self._clear_to_pass(k, side):
            # The side away from j has no room (keep-out ground, or the map's rim): a standing
            # j is passed on its other side if that one has room. In a column on the map's
            # edge the away side is often over the rim; refused there, the two rovers squeezed
            # past in contact and one was pushed off the map.
            other = 0.0 if self._moving(j) else self._far_side(k, j)
            if other and self._clear_to_pass(k, other):
                self._traffic[k] = ("pass", j, other)
                self._follow(k, other)
                return BodyReport(Report.YIELDED, k, self.cells[j])
            # No side has room (and passing a moving j on its other side would cut across its
            # path): the higher id makes room, backing off along its track; the lower id waits
            # (the 4th element: retry after PASS_RETRY)
            self.refused_passes += 1
            self._traffic[k] = ("wait", j, self.world.time, "no room")
            if k < j or not self._reverse(k, MAKE_ROOM, BACK_SPEED):
                rover.stop()
            return BodyReport(Report.YIELDED, k, self.cells[j])
        self._traffic[k] = ("pass", j, side)
        self._follow(k, side)
        return BodyReport(Report.YIELDED, k, self.cells[j])

    def _clear_to_pass(self, k: int, side: float) -> bool:
        """The path a side-shift would follow (:meth:`_path`) keeps off keep-out ground of the
        traversability map, checked every PASS_CHECK_STEP metres from the rover on."""
        keep_out = self.world.keep_out_at
        px, py = self.rovers[k].pose.xy
        for x, y in self._path(k, side):
            n = max(1, math.ceil(math.hypot(x - px, y - py) / PASS_CHECK_STEP))
            for i in range(1, n + 1):
                f = i / n
                if keep_out(px + f * (x - px), py + f * (y - py)):
                    return False
            px, py = x, y
        return True

    def _lateral(self, k: int, j: int) -> float:
        """Rover j's offset [m] to the left (+) of rover k's heading."""
        a, b = self.rovers[k].pose, self.rovers[j].pose
        return -math.sin(a.yaw) * (b.x - a.x) + math.cos(a.yaw) * (b.y - a.y)

    def _pass_side(self, k: int, j: int) -> float:
        """Lateral shift [m] (+: right) away from rover j that keeps PASS_SEPARATION from it."""
        lateral = self._lateral(k, j)
        shift = max(0.0, PASS_SEPARATION - abs(lateral))
        return shift if lateral >= 0 else -shift

    def _far_side(self, k: int, j: int) -> float:
        """Lateral shift [m] (+: right) past rover j on its other side, PASS_SEPARATION beyond
        it (the way round when the side away from j has no room)."""
        lateral = self._lateral(k, j)
        shift = PASS_SEPARATION + abs(lateral)
        return -shift if lateral >= 0 else shift

    def halt(self, k: int) -> None:
        """The rover is out of the mission: wheels stop for good."""
        if k not in self._lost:  # the brain took it out (stranded) or a fault did
            self._lost[k] = self._loss(k, "halted")
        self._halted[k] = True
        self._recover[k] = False
        self._awaiting[k] = None
        self.rovers[k].stop()

    # ------------------------------------------------------------------ lost rovers
    def _manoeuvre(self, k: int) -> str:
        rover, state = self.rovers[k], self._traffic[k]
        if self._recover[k] or self._awaiting[k] is not None:
            return "recovering"
        if state is not None and state[0] in ("wait", "room"):
            return "backing_off" if rover.reversing else "waiting"
        if state is not None:
            return "passing"
        return "driving" if rover.status == DRIVING else "parked"

    def _loss(self, k: int, cause: str) -> dict:
        """What a lost rover was doing where: cause, cell, hazard level, manoeuvre, fault and
        its tilt over the last seconds (every TILT_SAMPLE s, degrees)."""
        rover = self.rovers[k]
        x, y = rover.cell
        terrain = self.world.terrain
        inside = 0 <= x < self.width and 0 <= y < terrain.hazard.shape[0]
        every = max(1, round(TILT_SAMPLE / self.world.config.control_period))
        tilts = list(rover.tilt_history)[::-1][::every][::-1]
        return {
            "robot": k,
            "cause": cause,
            "time": round(self.world.time, 2),
            "cell": [x, y],
            "hazard": int(terrain.hazard[y, x]) if inside else None,
            "manoeuvre": self._manoeuvre(k),
            "fault": rover.fault,
            "tilt_deg": [round(math.degrees(t), 1) for t in tilts],
        }

    def losses(self, stranded: Sequence[int]) -> list[dict]:
        """Every rover out of the mission, with its cause: ``tipped``, ``fell_through_terrain``
        (a simulation error, never a tip), ``stranded`` (the brain found it could not drive out
        of where it stood), ``fault`` (taken out by an injected fault)."""
        out = []
        for k, entry in sorted(self._lost.items()):
            if entry["cause"] == "halted":
                entry = {**entry, "cause": "stranded" if k in stranded else "fault"}
            out.append(entry)
        return out

    def pose(self, k: int) -> tuple[float, float, float, float]:
        """(x, y, z, yaw) of rover k in world metres, for traces."""
        p = self.rovers[k].pose
        return (p.x, p.y, p.z, p.yaw)
