"""``marsbullet anomaly``: one dust-devil characterisation run on the grid body."""

from __future__ import annotations

import argparse
from typing import Any

from marsbullet.cli.common import add_run_arguments, emit
from marsbullet.runs import get_command


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "anomaly",
        help="locate a dust devil and estimate its strength (paper Section III-B)",
        description="Robots follow the field gradient and predict the devil's position and "
        "strength every step. Lengths in m, times in s, fields in V/m; see docs/anomaly.md.",
    )
    p.add_argument("--robots", type=int, default=2, help="number of robots (default 2)")
    p.add_argument(
        "--share",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="share gradients and readings between robots (default: share)",
    )
    p.add_argument(
        "--estimator",
        default="extended_gradients",
        help="extended_gradients (paper) | nls | nls_moving (default extended_gradients)",
    )
    p.add_argument("--field", default="paper", help="paper (S/r^2) | physical (image charge)")
    p.add_argument("--moving", type=float, default=0.0, metavar="SPEED", help="devil speed m/s")
    p.add_argument("--devils", type=int, default=1, metavar="K", help="random devils (default 1)")
    p.add_argument(
        "--devil-at",
        type=float,
        nargs=2,
        action="append",
        metavar=("X", "Y"),
        help="place a devil at X Y metres (repeatable; replaces --devils)",
    )
    p.add_argument("--strength", type=float, help="devil strength (paper: V*m; physical: V/m)")
    p.add_argument("--scaling-factor", type=float, help="extended_gradients line factor (5)")
    p.add_argument("--steps", type=int, help="step cap (default 100)")
    p.add_argument("--step-seconds", type=float, help="duration of one step in s (default 5)")
    p.add_argument("--lifetime", type=float, help="devil lifetime in s (default: forever)")
    p.add_argument("--mill-sigma", type=float, help="field-mill noise sigma V/m (default 0)")
    p.add_argument("--mill-offset", type=float, help="field-mill offset bound V/m (default 0)")
    p.add_argument("--mill-gain", type=float, help="field-mill mount gain (default 1)")
    p.add_argument("--body", default="grid", help="grid (paper ABM) | physics (PyBullet rovers)")
    p.add_argument("--map", help="flat | rugged | PATH hazard map (default: open field)")
    p.add_argument("--cell-size", type=float, help="cell size in m (default 1)")
    p.add_argument("--readings", help="physics: per_cell (default) | track (every mill sample)")
    add_run_arguments(p)
    p.set_defaults(handler=_handle)


def params_from_args(args: argparse.Namespace) -> dict[str, Any]:
    data: dict[str, Any] = {
        "robots": args.robots,
        "share": args.share,
        "estimator": args.estimator,
        "field": args.field,
        "moving": args.moving,
        "devils": args.devils,
        "body": args.body,
    }
    if args.devil_at:
        data["devil_list"] = [{"x": x, "y": y} for x, y in args.devil_at]
    optional = {
        "strength": args.strength,
        "scaling_factor": args.scaling_factor,
        "steps": args.steps,
        "step_seconds": args.step_seconds,
        "lifetime": args.lifetime,
        "mill_sigma": args.mill_sigma,
        "mill_offset": args.mill_offset,
        "mill_gain": args.mill_gain,
        "map": args.map,
        "cell_size": args.cell_size,
        "readings": args.readings,
    }
    data.update({k: v for k, v in optional.items() if v is not None})
    return data


def _fmt(v: float | None, unit: str) -> str:
    return "n/a" if v is None else f"{v:.3g} {unit}"


def _handle(args: argparse.Namespace) -> int:
    command = get_command("anomaly")
    params = command.params(params_from_args(args))
    record = command.module.run(params, args.seed)
    summary = (
        f"anomaly: {params.robots} robot(s), {'shared' if params.share else 'not shared'}, "
        f"{params.estimator}, {params.field} field, {len(record['devils'])} devil(s), "
        f"seed {args.seed}\n"
        f"final distance error {_fmt(record['final_distance_error'], 'm')}, "
        f"final strength error {_fmt(record['final_strength_error'], record['strength_units'])}"
    )
    if "sim_time" in record:
        summary += f"\n{params.body} body, map {record['map_name']}: {record['sim_time']:.0f} s"

    emit(record, args.json, summary)
    return 0
