"""``marsbullet explore``: one communication-constrained exploration run on the grid body."""

from __future__ import annotations

import argparse

from marsbullet.cli.common import add_run_arguments, as_flag, emit, params_from_args
from marsbullet.core.errors import InputError


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH, e.g. 200x200, got {text!r}") from None
    return (w, h)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "explore",
        help="one exploration run (base station or pairwise rendezvous) on the grid body",
        description="Greedy frontier exploration with a fixed base station or pairwise "
        "intermittent rendezvous (paper Section III-A). Headless; --json for one JSON object.",
    )
    p.add_argument("--map", default="rugged", help="rugged | flat | random | PATH (.npz/.npy/.png)")
    p.add_argument("--size", type=_size, help="WxH for --map random (default 100x100)")
    p.add_argument("--strategy", default="rendezvous", help="base | rendezvous | none")
    p.add_argument("--robots", type=int, default=3)
    p.add_argument(
        "--connection-time",
        type=float,
        default=None,
        help="threshold on new data before a transfer (default 400)",
    )
    p.add_argument("--sensing-radius", type=float, default=None, help="cells (default 3)")
    p.add_argument("--frontier", default=None, help="nearest (default) | uniform (literal paper)")
    p.add_argument("--replan", default=None, help="on_known (default) | trip")
    p.add_argument(
        "--metric",
        default=None,
        help="per_robot (default, Table I) | total (moves / cells, literal)",
    )
    p.add_argument("--short-range", type=float, default=None, help="cells (default 2)")
    p.add_argument("--long-range", type=float, default=None, help="cells (default unlimited)")
    p.add_argument("--max-steps", type=int, default=None)
    p.add_argument(
        "--body",
        default=None,
        help="grid (default) | physics: the same brain driving PyBullet rovers",
    )
    p.add_argument(
        "--cell-size", type=float, default=None, help="physics body: metres per cell (default 2)"
    )
    p.add_argument(
        "--line-of-sight",
        action="store_true",
        default=None,
        help="physics body: sense only cells in line of sight over the terrain",
    )
    p.add_argument(
        "--fault",
        action="append",
        default=None,
        metavar="SPEC",
        help="fault to inject (repeatable): lose:ROBOT@TICK, dropout:P, burst:P_BAD,P_GOOD, "
        "base-down:T0-T1, stall:ROBOT@TICK+TICKS (physics); docs/faults.md",
    )
    add_run_arguments(p)
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from marsbullet.missions import exploration

    values = {
        "map": args.map,
        "size": args.size,
        "strategy": args.strategy,
        "robots": args.robots,
        "connection_time": args.connection_time,
        "sensing_radius": args.sensing_radius,
        "frontier": args.frontier,
        "replan": args.replan,
        "metric": args.metric,
        "short_range": args.short_range,
        "long_range": args.long_range,
        "max_steps": args.max_steps,
        "body": args.body,
        "cell_size": args.cell_size,
        "line_of_sight": args.line_of_sight,
        "faults": args.fault,
    }
    params = params_from_args(exploration.Params, values, {"faults": "--fault"})
    if args.seed < 0:
        raise InputError("--seed", "must be a non-negative integer")
    try:
        record = exploration.run(params, args.seed)
    except InputError as exc:  # e.g. a malformed map file, found when the run loads it
        raise as_flag(exc) from None
    summary = (
        f"{params.strategy} x{params.robots} on {record['map_name']}: "
        f"{'completed' if record['completed'] else 'NOT completed'} in {record['steps']} steps, "
        f"{record['moves']} moves, {record['cells_seen']} cells seen "
        f"({record['accessible_cells']} accessible), "
        f"moves per cell seen {record['movement_per_cell']:.3f}, "
        f"{record['exchanges']} exchanges, {100 * record['transfer_share']:.0f}% of moves "
        "travelling to transfers"
    )
    emit(record, args.json, summary)
    return 0
