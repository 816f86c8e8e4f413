"""``marsbullet reproduce [STUDY]``: regenerate a study's tables and figures (:data:`STUDIES`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from marsbullet.core.errors import InputError
from marsbullet.core.paths import writable_dir

#: Bounds: runs per configuration (a study's runs and memory follow from it), worker processes.
MAX_SEEDS = 1000
MAX_WORKERS = 256

#: Every study ``reproduce`` runs: what it gives in a few words (the top-level ``--help``) and
#: in full (``reproduce --help``). The first is the default.
STUDY_HELP = {
    "exploration": (
        "Table I + Figs 6-7",
        "the paper's exploration study on the grid body (both maps x both strategies x 1-5 "
        "robots x min/max connectionTime x 20 seeds) -> Table I (side by side with the paper) "
        "and Figs 6-7",
    ),
    "anomaly": (
        "Figs 3-5",
        "20 runs x {2, 5} robots x {shared, not shared} with extended_gradients -> Figs 4-5 "
        "and a Fig 3 single run",
    ),
    "risk": (
        "a lost robot and radio faults",
        "base vs rendezvous with one robot really lost (and radio dropouts) -> docs/faults.md",
    ),
    "radio": (
        "F1-F4 under three radios and two meeting rules",
        "the exploration findings F1-F4 on both bodies under the paper's, a one-ray and a UHF "
        "radio, with the paper's and link-aware meeting points -> radio.md, verdicts.csv, "
        "radio_effects.png; the full design's scale part: the paper's 10 km site on the grid "
        "under link budgets, a power sweep and timed exchanges -> scale_*.csv, scale_radio.md "
        "(docs/radio.md)",
    ),
    "devils": (
        "passing and several dust devils, a sol-long campaign",
        "devils at 5-20 m/s tracked by a standing array of mills (line, triangle, grid) vs the "
        "gradient chase, two devils at once, and a campaign of sols at the Martian devil rate "
        "-> targets.md, runs.csv, figures (docs/anomaly.md)",
    ),
    "validation": (
        "the paper's findings on grid vs physics",
        "every paper finding paired on the grid and the physics body -> verdicts.csv/.md "
        "(docs/validation.md)",
    ),
}
STUDIES = tuple(STUDY_HELP)


def register(sub: argparse._SubParsersAction) -> None:
    short = "; ".join(f"{name} ({brief})" for name, (brief, _) in STUDY_HELP.items())
    p = sub.add_parser(
        "reproduce",
        help=f"regenerate a study's results: {short}; default {STUDIES[0]}",
        description=" ".join(f"{name}: {full}." for name, (_, full) in STUDY_HELP.items())
        + " Runs through the resumable sweep runner; PNG + CSV.",
    )
    p.add_argument(
        "study",
        nargs="?",
        default=STUDIES[0],
        help=" | ".join(STUDIES) + f" (default {STUDIES[0]})",
    )
    p.add_argument(
        "--out",
        default=None,
        help="default results/<study>; a new or empty folder, or one of this study's own (resumed)",
    )
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument(
        "--seeds",
        type=int,
        default=20,
        help="runs per configuration (default 20); validation: run the plan's first N seeds "
        "only (a stage: a later pass with a larger N resumes the same stores)",
    )
    p.add_argument("--quick", action="store_true", help="3 seeds per configuration")
    p.add_argument(
        "--body",
        default=None,
        help="radio: grid | physics | grid,physics (default both): run one body's half",
    )
    p.add_argument(
        "--part",
        default=None,
        help="radio: f4 (the F4 question's arms, 2 m cells) | scale (the paper's 10 km site on "
        "the grid: link budgets, a power sweep, timed exchanges) | f4,scale (the default; the "
        "quick design has the F4 question alone)",
    )
    p.add_argument("--backend", default="local", help="validation: local | dask (sweep runner)")
    p.add_argument("--scheduler", default=None, help="validation: Dask scheduler address")
    p.add_argument(
        "--report-only",
        action="store_true",
        help="validation: write the tables and figures from the runs finished so far, "
        "running nothing",
    )
    p.add_argument(
        "--docs",
        default=None,
        action="append",
        help="validation: also rewrite the blocks of this page (docs/validation.md, docs/radio.md, "
        "docs/studies/validation.md) "
        "generated from the output folder (by its name: reference, reference_quick, ...); "
        "repeat it for several pages; "
        "radio, devils: rewrite the study's blocks the page has (radio: the F4 question's in "
        "docs/studies/radio.md, the scale part's in docs/radio.md)",
    )
    p.set_defaults(handler=handle)


#: Written into every folder ``reproduce`` writes to: which study it holds, so that a second
#: ``reproduce`` of that study resumes there and nothing else is ever written over.
MARKER = ".marsbullet-study"


def _holds_study(out: Path, study: str) -> str | None:
    """The study the folder ``out`` holds (its marker, or for folders written before markers
    existed the sweep paths in its store's manifest), or None."""
    import json

    try:
        return str(json.loads((out / MARKER).read_text(encoding="utf-8"))["study"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    from marsbullet.sweep.store import ResultStore

    for manifest in sorted(out.glob("store/**/manifest.jsonl")):
        for entry in ResultStore(manifest.parent).manifest():
            path = str((entry.get("sweep") or {}).get("path") or "")
            for name in STUDIES:
                if path.endswith(f"marsbullet reproduce {name}") or (
                    name == "validation" and "/validation/" in f"/{path}"
                ):
                    return name
    return None


def claim_out(out: Path, study: str) -> Path:
    """``out`` for ``study``: a new or empty folder, or one holding that study's own results
    (then the study resumes there); InputError naming ``--out`` otherwise, so a user's own
    files (``summary.json``, ``runs.csv``, ...) are never overwritten."""
    import json

    from marsbullet.core.paths import atomic_write

    if out.is_dir() and any(out.iterdir()):
        held = _holds_study(out, study)
        if held is None:
            raise InputError(
                "--out",
                f"{out} is not empty and holds no results of `marsbullet reproduce {study}`: "
                "choose a new or empty folder",
            )
        if held != study:
            raise InputError("--out", f"{out} holds the {held!r} study, not {study!r}")
    out = writable_dir(out, "--out")
    if not (out / MARKER).is_file():
        atomic_write(out / MARKER, (json.dumps({"study": study}) + "\n").encode())
    return out


def _text(path: str) -> str:
    """A page's text, or empty if it cannot be read (read_page then names the problem)."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return ""


def handle(args: argparse.Namespace) -> int:
    if args.study not in STUDIES:
        raise InputError("study", f"unknown study {args.study!r}; choose {', '.join(STUDIES)}")
    seeds = 3 if args.quick else args.seeds
    if not 1 <= seeds <= MAX_SEEDS:
        raise InputError("--seeds", f"must be in 1..{MAX_SEEDS}, got {seeds}")
    if not 1 <= args.workers <= MAX_WORKERS:
        raise InputError("--workers", f"must be in 1..{MAX_WORKERS}, got {args.workers}")
    if args.backend not in ("local", "dask"):
        raise InputError("--backend", f"expected local or dask, got {args.backend!r}")
    if args.scheduler and args.study != "validation":
        raise InputError("--scheduler", "only the validation study takes a scheduler address")
    if args.report_only and args.study not in ("validation", "radio"):
        raise InputError(
            "--report-only", "only the validation and radio studies have a report-only mode"
        )
    bodies = ("grid", "physics")
    if args.body is not None:
        if args.study != "radio":
            raise InputError("--body", "only the radio study runs one body's half")
        bodies = tuple(b.strip() for b in args.body.split(","))
        if (
            not bodies
            or any(b not in ("grid", "physics") for b in bodies)
            or len(set(bodies)) < len(bodies)
        ):
            raise InputError("--body", f"expected grid, physics or grid,physics, got {args.body!r}")
        if "grid" not in bodies:
            raise InputError(
                "--body", "every arm is compared with the grid's paper runs: include grid"
            )
    parts = None
    if getattr(args, "part", None) is not None:
        from marsbullet.studies.radio import PARTS

        if args.study != "radio":
            raise InputError("--part", "only the radio study has parts")
        parts = tuple(x.strip() for x in args.part.split(","))
        if not parts or any(x not in PARTS for x in parts) or len(set(parts)) < len(parts):
            raise InputError("--part", f"expected f4, scale or f4,scale, got {args.part!r}")
        if args.quick and "scale" in parts:
            raise InputError("--part", "the quick design has no scale part (the full one has)")
    pages = list(getattr(args, "docs", None) or [])
    docs = pages[0] if pages else None
    if docs is not None and args.study not in ("validation", "radio", "devils"):
        raise InputError(
            "--docs", "only the validation, radio and devils studies write docs blocks"
        )
    if len(pages) > 1 and args.study != "validation":
        raise InputError("--docs", "only the validation study rewrites several pages")
    if docs is not None and args.study == "devils":
        from marsbullet.core.docblocks import read_page
        from marsbullet.studies.devils import docs_block as devils_block

        read_page(docs, devils_block(args.quick))  # before the runs: fail now, not after them
    if docs is not None and args.study == "radio":
        from marsbullet.core.docblocks import markers, read_page
        from marsbullet.studies.radio import docs_block, parts_of, scale_docs_block

        who = {"f4": docs_block(args.quick, bodies), "scale": scale_docs_block()}
        mine = [who[x] for x in parts_of(args.quick, parts)]
        found = [w for w in mine if markers(w)[0] in _text(docs)]
        # before the runs: fail now, not after them (a page with none of the parts' blocks)
        read_page(docs, (found or mine)[0])
    for page in pages:
        if not Path(page).is_file():
            raise InputError("--docs", f"{page} is not a file")
    if args.out is not None and not args.out.strip():
        raise InputError("--out", "expected a folder name, got an empty string")
    if args.study == "validation":  # what the study reads and rewrites, before any work
        from marsbullet.cli.report_only import check_docs_page, check_report_only

        folder = Path(args.out) if args.out else Path("results") / args.study
        if args.report_only:
            check_report_only(folder, docs)
        elif docs is not None:
            check_docs_page(folder, docs)
        for page in pages[1:]:
            check_docs_page(folder, page)
    out = claim_out(Path(args.out) if args.out else Path("results") / args.study, args.study)
    if args.study == "risk":
        from marsbullet.studies.risk import reproduce as risk

        files = risk(out, seeds, args.workers)
        sys.stdout.write((out / "risk.md").read_text())
        sys.stdout.write(f"\nwrote {out}/: {', '.join(files)}\n")
        return 0
    if args.study == "validation":  # its own design: see docs/validation.md
        from marsbullet.studies.validation import reproduce as validation

        files = validation(
            out,
            args.quick,
            args.workers,
            args.backend,
            args.scheduler,
            args.report_only,
            seeds=None if args.quick else seeds,
        )
        sys.stdout.write(f"wrote {out}/: {', '.join(files)}\n")
        from marsbullet.core.errors import EXIT_PARTIAL
        from marsbullet.report.validation import write_docs

        status = 0
        for page in pages:
            try:
                parts = write_docs(out, Path(page))
            except OSError as exc:  # the study's outputs are written: partial, not bad input
                reason = exc.strerror or exc
                sys.stderr.write(f"marsbullet reproduce: error: --docs: cannot rewrite {page}: "
                                 f"{reason} (the study's outputs are written)\n")  # fmt: skip
                status = EXIT_PARTIAL
                continue
            sys.stdout.write(f"rewrote {page}: {', '.join(parts) or 'no block of ' + out.name}\n")
        return status
    if args.study == "radio":
        from marsbullet.studies.radio import reproduce as radio

        files = radio(
            out,
            args.quick,
            args.workers,
            args.backend,
            docs=docs,
            bodies=bodies,
            report_only=args.report_only,
            parts=parts,
        )
        for name in ("radio.md", "scale_radio.md"):
            if name in files:
                sys.stdout.write((out / name).read_text())
        sys.stdout.write(f"\nwrote {out}/: {', '.join(files)}\n")
        return 0
    if args.study == "devils":
        from marsbullet.studies.devils import reproduce as devils
        from marsbullet.sweep.runner import RunsFailed

        try:
            files = devils(out, args.quick, args.workers, docs=docs)
        except RunsFailed as exc:  # a run's error is data in the store: one line, not a trace
            sys.stderr.write(f"marsbullet reproduce: error: {exc}\n")
            return 1
        sys.stdout.write((out / "targets.md").read_text())
        sys.stdout.write(f"\nwrote {out}/: {', '.join(files)}\n")
        return 0
    if args.study == "anomaly":
        from marsbullet.studies.anomaly import reproduce_figs

        files = reproduce_figs(out, range(seeds), args.workers)
        sys.stdout.write(f"wrote {out}/: {', '.join(files)}\n")
        return 0
    from marsbullet.studies.exploration import reproduce

    table = reproduce(out, seeds, args.workers)
    sys.stdout.write(table)
    sys.stdout.write(
        f"\nwrote {out}/: table_i.{{md,csv,png}}, fig6/fig7 PNG + CSV, runs.jsonl, store/\n"
    )
    return 0
