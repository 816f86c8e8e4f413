"""``marsbullet drive``: spawn rover(s) on a map in the physics body and drive waypoints."""

from __future__ import annotations

import argparse

from marsbullet.cli.common import add_run_arguments, as_flag, emit, params_from_args, traced_run
from marsbullet.core.errors import InputError

FLAGS = {"starts": "--start", "urdf": "--urdf", "waypoints": "--waypoints", "map": "--map"}


def _pair(text: str, flag: str, kind=float) -> tuple:
    try:
        x, y = (kind(v) for v in text.split(","))
    except ValueError:
        raise InputError(flag, f"expected X,Y, got {text!r}") from None
    return (x, y)


def _waypoints(text: str) -> list[tuple[float, float]]:
    return [_pair(p.strip(), "--waypoints") for p in text.split(";") if p.strip()]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "drive",
        help="drive rover(s) along waypoints on a PyBullet heightfield (physics body)",
        description="Spawn rovers on a map's heightfield (Mars gravity, DIRECT mode), drive "
        "them through waypoints given in cells, and report final pose, arrived/stuck/tipped, "
        "time and distance. Headless unless --gui; --json for one JSON object.",
    )
    p.add_argument("--map", default="flat", help="rugged | flat | PATH (.npz/.npy/.png)")
    p.add_argument("--urdf", default=None, help="rover URDF (default: shipped rover.urdf)")
    p.add_argument(
        "--start", action="append", default=None, metavar="X,Y", help="start cell (repeat)"
    )
    p.add_argument("--waypoints", default="", metavar="X,Y;X,Y", help="cells to drive through")
    p.add_argument("--cell-size", type=float, default=None, help="metres per cell (default 1)")
    p.add_argument("--physics-dt", type=float, default=None, help="s (default 1/60)")
    p.add_argument(
        "--control-period", type=float, default=None, help="s, a multiple of --physics-dt (0.1)"
    )
    p.add_argument("--solver-iterations", type=int, default=None, help="default 10")
    p.add_argument("--max-speed", type=float, default=None, help="m/s (default 0.2)")
    p.add_argument("--timeout", type=float, default=None, help="s of sim time (default 600)")
    p.add_argument("--gui", action="store_true", help="open the PyBullet GUI")
    add_run_arguments(p)
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from marsbullet.missions import drive

    if args.seed < 0:
        raise InputError("--seed", "must be a non-negative integer")
    values = {
        "map": args.map,
        "urdf": args.urdf,
        "starts": [_pair(s, "--start", int) for s in args.start] if args.start else None,
        "waypoints": _waypoints(args.waypoints),
        "cell_size": args.cell_size,
        "physics_dt": args.physics_dt,
        "control_period": args.control_period,
        "solver_iterations": args.solver_iterations,
        "max_speed": args.max_speed,
        "timeout": args.timeout,
        "gui": args.gui or None,
    }
    params = params_from_args(drive.Params, values, FLAGS)
    try:
        record = traced_run(drive.run, params, args.seed, args)
    except InputError as exc:
        raise as_flag(exc, FLAGS) from None
    lines = [
        f"{r['name']}: {r['status']}{' (' + r['fault'] + ')' if r['fault'] else ''} at "
        f"({r['pose']['x']:.2f}, {r['pose']['y']:.2f}) m, cell {tuple(r['cell'])}, "
        f"{r['distance']:.2f} m in {r['time']:.1f} s"
        for r in record["rovers"]
    ]
    rtf = record["timing"]["realtime_factor"]
    lines.append(f"{record['map']}: {record['sim_time']:.1f} s simulated at {rtf}x real time")
    emit(record, args.json, "\n".join(lines))
    return 0
