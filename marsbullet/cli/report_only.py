"""``reproduce validation --report-only``: its inputs checked before any work.

A report is only as good as the folder it reads: a folder that is missing or holds no runs would
give a full "inconclusive" analysis of nothing, and a damaged ``runs.csv`` (truncated, a garbage
line, a metric that is not a number) would fail deep in the analysis. Both are refused here, in
one line naming the file, the line and the column (:class:`InputError`, exit status 2).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

from marsbullet.core.errors import InputError

#: Columns of runs.csv read as whole numbers, and as numbers (empty: not measured).
INTEGER = ("robots", "seed")
NUMBER = ("steps", "moves_per_cell", "mean_unique", "peak_unique", "error_mean", "error_early")
BOOLEAN = ("share", "completed")  # True, False or empty
#: Columns of an older folder's exploration_pairs.csv, per body.
PAIRS = ("strategy", "robots", "seed")
PAIRS_BODY = ("{}_termination", "{}_steps", "{}_moves_per_cell")
#: A runs.csv line longer than this is not a run row (csv's own field limit is 128 kB).
MAX_LINE = 1 << 16


def _number(value: str, whole: bool) -> bool:
    try:
        x = int(value) if whole else float(value)
    except ValueError:
        return False
    return whole or not math.isinf(x)


def _rows(path: Path, required: tuple[str, ...]):
    """(line number, row) of a CSV file whose every line has the header's columns."""
    try:
        data = path.read_bytes()  # a study's CSV is small; decoded whole to place a bad byte
    except OSError as exc:
        raise InputError(str(path), f"cannot read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(str(path), f"line {line}: not UTF-8 text ({exc.reason})") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, None)
        if header is None:
            raise InputError(str(path), "line 1: empty file, no header")
        missing = [c for c in required if c not in header]
        if missing:
            raise InputError(str(path), f"line 1: no column {missing[0]!r} in the header")
        for fields in reader:
            line = reader.line_num
            if not fields:
                continue
            if len(fields) != len(header):
                column = header[len(fields)] if len(fields) < len(header) else "(extra)"
                raise InputError(
                    str(path),
                    f"line {line}, column {column!r}: {len(fields)} fields, the header has "
                    f"{len(header)} (a truncated or damaged line)",
                )
            yield line, dict(zip(header, fields, strict=True))
    except csv.Error as exc:
        raise InputError(str(path), f"line {reader.line_num}: not CSV ({exc})") from None


def _bad(path: Path, line: int, column: str, value: str, expected: str) -> InputError:
    shown = value if len(value) <= 40 else value[:40] + "..."
    return InputError(str(path), f"line {line}, column {column!r}: {shown!r} is not {expected}")


def check_runs_csv(path: Path, sweeps: tuple[str, ...]) -> int:
    """Every row of ``runs.csv`` readable as the analysis reads it; returns how many rows."""
    n = 0
    for line, row in _rows(path, ("sweep", "status", *INTEGER, *NUMBER, *BOOLEAN)):
        if row["sweep"] not in sweeps:
            raise _bad(path, line, "sweep", row["sweep"], "one of " + ", ".join(sweeps))
        for column in INTEGER:
            if not _number(row[column], whole=True):
                raise _bad(path, line, column, row[column], "a whole number")
        for column in NUMBER:
            if row[column] != "" and not _number(row[column], whole=False):
                raise _bad(path, line, column, row[column], "a finite number or empty")
        for column in BOOLEAN:
            if row[column] not in ("", "True", "False"):
                raise _bad(path, line, column, row[column], "True, False or empty")
        n += 1
    return n


def check_pairs_csv(path: Path) -> int:
    """Every row of an older folder's ``exploration_pairs.csv`` readable; returns how many."""
    body = tuple(c.format(b) for b in ("grid", "physics") for c in PAIRS_BODY)
    n = 0
    for line, row in _rows(path, (*PAIRS, *body)):
        for column in ("robots", "seed"):
            if not _number(row[column], whole=True):
                raise _bad(path, line, column, row[column], "a whole number")
        for column in body:
            if not column.endswith("_termination") and not _number(row[column], whole=False):
                raise _bad(path, line, column, row[column], "a finite number")
        n += 1
    return n


def _committed_runs(stores: Path) -> bool:
    """Whether any store under ``stores`` holds a finished run (its keys: no record is read)."""
    from marsbullet.sweep import ResultStore

    return any(ResultStore(m.parent).keys() for m in stores.glob("*/manifest.jsonl"))


def check_report_only(out: Path, docs: str | None) -> None:
    """The folder a ``--report-only`` reads holds runs it can read, and the ``--docs`` page has
    this folder's blocks and can be rewritten; InputError before any work otherwise."""
    from marsbullet.studies.validation_effects import KEYS

    if not out.is_dir():
        raise InputError("--out", f"{out} does not exist: --report-only reads a study's folder")
    summary = out / "summary.json"
    if summary.is_file():
        try:
            made = json.loads(summary.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise InputError(str(summary), f"not JSON ({exc})") from None
        if not isinstance(made, dict) or not isinstance(made.get("design", {}), dict):
            raise InputError(str(summary), "expected an object with a 'design' object")
    if (out / "stores").is_dir():
        if not _committed_runs(out / "stores"):
            raise InputError("--out", f"{out}/stores holds no finished runs: nothing to report")
    elif (out / "runs.csv").is_file():
        if not check_runs_csv(out / "runs.csv", tuple(KEYS)):
            raise InputError(str(out / "runs.csv"), "no runs: nothing to report")
    elif (out / "exploration_pairs.csv").is_file():
        if not check_pairs_csv(out / "exploration_pairs.csv"):
            raise InputError(str(out / "exploration_pairs.csv"), "no runs: nothing to report")
    else:
        raise InputError(
            "--out", f"{out} holds no runs (no stores/, runs.csv or exploration_pairs.csv)"
        )
    if docs is not None:
        check_docs_page(out, docs)


def check_docs_page(out: Path, docs: str) -> None:
    """The ``--docs`` page of the validation study has a block generated from the folder
    ``out`` (by its name) and can be rewritten; InputError naming ``--docs`` otherwise."""
    from marsbullet.core.docblocks import check_rewritable
    from marsbullet.report.validation import docs_marker

    # any block generated from this folder: the marker up to the block's name
    who = docs_marker(out.name, "").rsplit(": ", 1)[0]
    try:
        text = Path(docs).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("--docs", f"cannot read {docs}: {exc}") from None
    if who not in text:
        raise InputError("--docs", f"{docs} has no block generated from {out.name} ({who})")
    check_rewritable(docs)


__all__ = ["check_docs_page", "check_pairs_csv", "check_report_only", "check_runs_csv"]
