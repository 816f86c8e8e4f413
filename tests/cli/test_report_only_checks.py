"""``--report-only``'s input checks, each refusal with its exact one-line message: a folder's
``summary.json``, its ``stores/``, its ``runs.csv`` or an older folder's
``exploration_pairs.csv``, and the ``--docs`` page (fast enough for the mutation run,
docs/testing.md)."""

from __future__ import annotations

import locale
from pathlib import Path

import pytest

from marsbullet.cli.report_only import (
    check_docs_page,
    check_pairs_csv,
    check_report_only,
    check_runs_csv,
)
from marsbullet.core.errors import InputError
from marsbullet.report.validation import docs_marker
from marsbullet.studies.validation_effects import KEYS

ROOT = Path(__file__).resolve().parents[2]
QUICK = ROOT / "experiments" / "validation" / "reference_quick"
RUNS = (QUICK / "runs.csv").read_text(encoding="utf-8").splitlines(keepends=True)
PAIRS = (QUICK / "exploration_pairs.csv").read_text(encoding="utf-8").splitlines(keepends=True)
SWEEPS = tuple(KEYS)


def _refused(fn, *args, field: str, message: str) -> None:
    with pytest.raises(InputError) as err:
        fn(*args)
    assert (err.value.field, err.value.message) == (field, message)


def _csv(tmp_path: Path, lines: list[str], name: str = "runs.csv") -> Path:
    path = tmp_path / name
    path.write_text("".join(lines), encoding="utf-8")
    return path


def _set(line: str, column: str, value: str, header: str = RUNS[0]) -> str:
    """``line`` of a CSV with ``header`` with ``column`` set to ``value``."""
    names = header.rstrip("\n").split(",")
    fields = line.rstrip("\n").split(",")
    fields[names.index(column)] = value
    return ",".join(fields) + "\n"


def test_a_good_runs_csv_counts_every_row_and_skips_blank_lines(tmp_path):
    assert check_runs_csv(_csv(tmp_path, RUNS), SWEEPS) == len(RUNS) - 1
    blank = _csv(tmp_path, [*RUNS[:3], "\n", *RUNS[3:]])
    assert check_runs_csv(blank, SWEEPS) == len(RUNS) - 1
    # a bad row after a blank line is still read
    after = _csv(tmp_path, [*RUNS[:3], "\n", _set(RUNS[3], "seed", "x"), *RUNS[4:]])
    _refused(check_runs_csv, after, SWEEPS, field=str(after),
             message="line 5, column 'seed': 'x' is not a whole number")  # fmt: skip


@pytest.mark.parametrize(
    ("column", "value", "message"),
    [("robots", "2.5", "'2.5' is not a whole number"),
     ("robots", "inf", "'inf' is not a whole number"),
     ("sweep", "nonsense", "'nonsense' is not one of " + ", ".join(KEYS)),
     ("steps", "inf", "'inf' is not a finite number or empty"),
     ("steps", "ten", "'ten' is not a finite number or empty"),
     ("completed", "yes", "'yes' is not True, False or empty"),
     ("seed", "x" * 40, repr("x" * 40) + " is not a whole number"),
     ("seed", "x" * 41, repr("x" * 40 + "...") + " is not a whole number")],
)  # fmt: skip
def test_a_bad_value_is_named_by_line_and_column(tmp_path, column, value, message):
    path = _csv(tmp_path, [RUNS[0], RUNS[1], _set(RUNS[2], column, value), *RUNS[3:]])
    _refused(check_runs_csv, path, SWEEPS, field=str(path),
             message=f"line 3, column {column!r}: {message}")  # fmt: skip


def test_a_damaged_runs_csv_is_named_by_line(tmp_path):
    path = _csv(tmp_path, [])
    _refused(check_runs_csv, path, SWEEPS, field=str(path),
             message="line 1: empty file, no header")  # fmt: skip
    path = _csv(tmp_path, [RUNS[0], RUNS[1].rstrip("\n") + ",extra\n"])
    _refused(check_runs_csv, path, SWEEPS, field=str(path),
             message="line 2, column '(extra)': 24 fields, the header has 23 "
                     "(a truncated or damaged line)")  # fmt: skip
    # a byte that is not UTF-8 on line 4 (after a blank first line, before more rows): the line
    # is found from the byte's place in the file
    latin1 = tmp_path / "latin1.csv"
    latin1.write_bytes(
        b"\n" + "".join(RUNS[:2]).encode() + b"exploration,\xe9\n" + "".join(RUNS[3:9]).encode()
    )
    _refused(check_runs_csv, latin1, SWEEPS, field=str(latin1),
             message="line 4: not UTF-8 text (invalid continuation byte)")  # fmt: skip
    path = _csv(tmp_path, [RUNS[0], "exploration," + "x" * 200_000 + "\n"])
    _refused(check_runs_csv, path, SWEEPS, field=str(path),
             message="line 2: not CSV (field larger than field limit (131072))")  # fmt: skip
    _refused(check_runs_csv, tmp_path, SWEEPS, field=str(tmp_path),
             message="cannot read: Is a directory")  # fmt: skip


@pytest.fixture
def c_locale():
    """The process's text encoding set to ASCII (a ``C`` locale), restored after."""
    old = locale.setlocale(locale.LC_CTYPE)
    locale.setlocale(locale.LC_CTYPE, "C")
    if locale.getpreferredencoding(False).lower().replace("-", "") == "utf8":
        locale.setlocale(locale.LC_CTYPE, old)
        pytest.skip("the C locale is UTF-8 here (UTF-8 mode)")
    yield
    locale.setlocale(locale.LC_CTYPE, old)


def test_the_folder_is_read_as_utf8_whatever_the_locale(tmp_path, c_locale):
    (tmp_path / "runs.csv").write_text(
        "".join([RUNS[0], _set(RUNS[1], "map", "café"), *RUNS[2:]]), encoding="utf-8"
    )
    (tmp_path / "summary.json").write_text('{"design": {"note": "é"}}', encoding="utf-8")
    page = tmp_path / "page.md"
    page.write_text("é " + docs_marker(tmp_path.name, "analysis") + "\n", encoding="utf-8")
    check_report_only(tmp_path, str(page))


def test_summary_json_must_be_an_object_with_a_design_object(tmp_path):
    _csv(tmp_path, RUNS)
    summary = tmp_path / "summary.json"
    summary.write_text('{"design": {"seeds": 2}}')
    check_report_only(tmp_path, None)
    summary.write_text("{}")  # an older summary without a design
    check_report_only(tmp_path, None)
    for bad in ("[1, 2]", '{"design": 3}'):
        summary.write_text(bad)
        _refused(check_report_only, tmp_path, None, field=str(summary),
                 message="expected an object with a 'design' object")  # fmt: skip
    summary.write_text("{not json")
    _refused(check_report_only, tmp_path, None, field=str(summary),
             message="not JSON (Expecting property name enclosed in double quotes: line 1 "
                     "column 2 (char 1))")  # fmt: skip


def test_stores_need_a_finished_run(tmp_path):
    store = tmp_path / "stores" / "exploration"
    (store / "runs" / "ab").mkdir(parents=True)
    (store / "manifest.jsonl").write_text("")
    _csv(tmp_path, RUNS)  # stores/ is read first: a runs.csv beside it does not count
    _refused(check_report_only, tmp_path, None, field="--out",
             message=f"{tmp_path}/stores holds no finished runs: nothing to report")  # fmt: skip
    (store / "runs" / "ab" / "abcd.json").write_text("{}")  # a commit file: one finished run
    check_report_only(tmp_path, None)


def test_an_older_folder_is_read_from_its_exploration_pairs(tmp_path):
    path = _csv(tmp_path, PAIRS, "exploration_pairs.csv")
    assert check_pairs_csv(path) == len(PAIRS) - 1
    check_report_only(tmp_path, None)
    _csv(tmp_path, PAIRS[:1], "exploration_pairs.csv")
    _refused(check_report_only, tmp_path, None, field=str(path),
             message="no runs: nothing to report")  # fmt: skip
    _csv(tmp_path, RUNS[:1])  # runs.csv is read before the pairs
    _refused(check_report_only, tmp_path, None, field=str(tmp_path / "runs.csv"),
             message="no runs: nothing to report")  # fmt: skip


@pytest.mark.parametrize(
    ("column", "value", "message"),
    [("robots", "two", "'two' is not a whole number"),
     ("seed", "1.5", "'1.5' is not a whole number"),
     ("grid_steps", "inf", "'inf' is not a finite number"),
     ("physics_moves_per_cell", "", "'' is not a finite number"),
     ("physics_termination", "anything", None)],
)  # fmt: skip
def test_a_bad_pairs_value_is_named(tmp_path, column, value, message):
    path = _csv(
        tmp_path, [PAIRS[0], _set(PAIRS[1], column, value, PAIRS[0]), *PAIRS[2:]], "pairs.csv"
    )
    if message is None:  # the termination columns are words
        assert check_pairs_csv(path) == len(PAIRS) - 1
        return
    _refused(check_pairs_csv, path, field=str(path),
             message=f"line 2, column {column!r}: {message}")  # fmt: skip


def test_no_runs_at_all_names_what_was_looked_for(tmp_path):
    _refused(check_report_only, tmp_path, None, field="--out",
             message=f"{tmp_path} holds no runs (no stores/, runs.csv or "
                     "exploration_pairs.csv)")  # fmt: skip


def test_the_docs_page_needs_a_block_of_this_very_folder(tmp_path):
    out = tmp_path / "run: 2"  # a folder name with the marker's own separator in it
    out.mkdir()
    page = tmp_path / "page.md"
    page.write_text(docs_marker("run: 3", "analysis") + "\n")  # another folder's block
    who = docs_marker("run: 2", "").rsplit(": ", 1)[0]
    _refused(check_docs_page, out, str(page), field="--docs",
             message=f"{page} has no block generated from run: 2 ({who})")  # fmt: skip
    page.write_text(docs_marker("run: 2", "effects") + "\n")
    check_docs_page(out, str(page))
    page.chmod(0o444)
    _refused(check_docs_page, out, str(page), field="--docs",
             message=f"{page} cannot be rewritten: it is read-only")  # fmt: skip
    gone = tmp_path / "gone.md"
    _refused(check_docs_page, out, str(gone), field="--docs",
             message=f"cannot read {gone}: [Errno 2] No such file or directory: "
                     f"'{gone}'")  # fmt: skip
