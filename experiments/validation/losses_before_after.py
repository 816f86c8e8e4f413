"""Rover losses by cause before and after a change of the physics rovers, run for run.

    python experiments/validation/losses_before_after.py [--docs docs/studies/validation.md]

From committed outputs only (no runs). Two matched comparisons, each pairing the same
configuration and seed on the same map:

* the validation study's full reference (the rovers before the redesign: no tilt protection)
  against the re-made partial reference (the redesigned rovers: tilt protection, recoveries,
  keep-out), on the five physics runs the partial reference has
  (``experiments/validation/{reference,reference_rovers_partial}/exploration_pairs.csv``);
* the physics stall check on the redesigned rovers before the map-edge fix against the same 72
  runs on the final defaults (``experiments/physics/reference/stall_check{_issue19,}.csv``).

Tilt protection stops a rover before it tips; a rover stopped for good on a slope it cannot
leave is then ``stranded``. So a drop in ``tipped`` can be a relabelling: the table counts
every loss by cause on both sides of each pair. Prints the Markdown; ``--docs`` writes it into
the page's generated block (a test checks the committed page against the committed CSVs).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS_WHO = "python experiments/validation/losses_before_after.py --docs"
VALIDATION = ROOT / "experiments" / "validation"
PHYSICS = ROOT / "experiments" / "physics" / "reference"


def _read(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _n(v: str | None) -> int:
    return int(float(v)) if v not in (None, "") else 0


def validation_pairs() -> list[dict[str, object]]:
    """The partial reference's physics runs and the full reference's run of the same
    configuration and seed: ends and losses by cause."""
    before = {
        (r["strategy"], r["robots"], r["seed"]): r
        for r in _read(VALIDATION / "reference" / "exploration_pairs.csv")
    }
    out = []
    for a in _read(VALIDATION / "reference_rovers_partial" / "exploration_pairs.csv"):
        b = before[(a["strategy"], a["robots"], a["seed"])]
        out.append(
            {
                "run": f"{a['strategy']} x {a['robots']}, seed {a['seed']}",
                "before_end": b["physics_termination"],
                "before_lost": _n(b["lost"]),
                "before_stranded": _n(b["stranded"]),
                "after_end": a["physics_termination"],
                "after_tipped": _n(a["tipped"]),
                "after_fell": _n(a["fell_through_terrain"]),
                "after_stranded": _n(a["stranded"]),
            }
        )
    return out


def stall_totals() -> list[dict[str, object]]:
    """The stall check's 72 runs before and after: runs completed and rovers by cause."""
    key = ("size", "robots", "strategy", "line_of_sight", "seed")
    sides = {
        "b777dd0, before the edge fix (stall_check_issue19.csv)": "stall_check_issue19.csv",
        "final defaults (stall_check.csv)": "stall_check.csv",
    }
    sides = {label: _read(PHYSICS / name) for label, name in sides.items()}
    runs = [{tuple(r[k] for k in key) for r in rows} for rows in sides.values()]
    assert runs[0] == runs[1], "the two stall checks are not the same runs"
    out = []
    for label, rows in sides.items():
        out.append(
            {
                "side": label,
                "runs": len(rows),
                "completed": sum(r["termination"] == "completed" for r in rows),
                "rovers": sum(_n(r["robots"]) for r in rows),
                "tipped": sum(_n(r["tipped"]) for r in rows),
                "fell": sum(_n(r["fell_through_terrain"]) for r in rows),
                "stranded": sum(_n(r["stranded"]) for r in rows),
            }
        )
    return out


def table() -> str:
    pairs = validation_pairs()
    lines = [
        "**Full reference (rovers before the redesign) against the redesigned rovers**, the same "
        "configuration and seed on the canonical rugged map (the partial reference's "
        f"{len(pairs)} physics runs):",
        "",
        "| run | before: end | before: lost (tipped or fell through) | before: stranded "
        "| after: end | after: tipped | after: fell through | after: stranded |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in pairs:
        lines.append(
            f"| {p['run']} | {p['before_end']} | {p['before_lost']} | {p['before_stranded']} "
            f"| {p['after_end']} | {p['after_tipped']} | {p['after_fell']} "
            f"| {p['after_stranded']} |"
        )
    tb = sum(int(p["before_lost"]) for p in pairs)
    sb = sum(int(p["before_stranded"]) for p in pairs)
    ta = sum(int(p["after_tipped"]) + int(p["after_fell"]) for p in pairs)
    sa = sum(int(p["after_stranded"]) for p in pairs)
    lines += [
        f"| **all** | | **{tb}** | **{sb}** | | **{ta}** (tipped or fell) | | **{sa}** |",
        "",
        f"Rovers lost to tipping or falling: {tb} before, {ta} after; rovers stranded: {sb} "
        f"before, {sa} after; all losses: {tb + sb} before, {ta + sa} after. "
        + (
            "The drop in tips is not a drop in losses: strandings rose by at least as much "
            "(tilt protection stops a rover before it tips, and a stopped rover that cannot "
            "leave is stranded; the redesign changed the rover too, so these runs do not "
            "separate the two). "
            if ta < tb and sa - sb >= tb - ta
            else ""
        )
        + "(The before records count tips and falls together as `lost`.)",
        "",
        "**The stall check** (random 24 x 24 and 48 x 48 rugged maps, 1-5 rovers, both "
        "strategies, line of sight on and off, 3 seeds; the same 72 runs on both sides, both "
        "on the redesigned rovers):",
        "",
        "| code | runs | completed | rovers | tipped | fell through | stranded |",
        "|---|---|---|---|---|---|---|",
    ]
    stall = stall_totals()
    for s in stall:
        lines.append(
            f"| {s['side']} | {s['runs']} | {s['completed']} | {s['rovers']} | {s['tipped']} "
            f"| {s['fell']} | {s['stranded']} |"
        )
    if stall[1]["tipped"] < stall[0]["tipped"] and stall[1]["stranded"] <= stall[0]["stranded"]:
        lines += [
            "",
            "Here the tips went with no rise in strandings (the tipped rovers were pushed over "
            "the map's edge, which the edge fix removed: docs/studies/physics.md, "
            '"The map\'s edge").',
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--docs", type=Path, default=None, help="page with the table's block")
    args = ap.parse_args(argv)
    from marsbullet.core.docblocks import read_page, write_block
    from marsbullet.core.errors import InputError

    text = table()
    if args.docs is not None:
        try:
            read_page(args.docs, DOCS_WHO)
        except InputError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        write_block(args.docs, DOCS_WHO, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
