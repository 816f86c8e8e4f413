"""The results store of a sweep: one directory, one committed pair of files per run.

Layout of ``DIR``::

    manifest.jsonl              append-only: a line per sweep start/end (versions, inputs, options)
    sweeps/<sha>.toml           copy of every sweep file run into DIR (the inputs, verbatim)
    runs/<kk>/<key>.parquet     one row: identity, ``param.*`` and the flattened record
                                (scalars as columns, list-valued series as list columns)
    runs/<kk>/<key>.json        the commit record: status, exact JSON record, checksums
    summary.parquet, .csv       one row per run, scalar columns only (rebuilt after each sweep)

A run is *finished* when its JSON commit file exists, its own checksum matches and the Parquet file
next to it has the SHA-256 the commit file names. Both files are written atomically (temporary
file, fsync, ``os.replace``, fsync of the directory), Parquet first, so a sweep killed at any
instant leaves each run either finished or visibly unfinished (then it is simply redone), and a
file damaged later is detected by its checksum and recomputed.

Only the sweep's parent process writes here.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import io
import json
import os
import platform
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from marsbullet.core.errors import InputError
from marsbullet.core.paths import atomic_write
from marsbullet.sweep.execute import Outcome
from marsbullet.sweep.spec import Task, canonical_json

FORMAT = 1
ID_COLUMNS = ("key", "command", "seed", "status", "error", "elapsed_s", "cpu_s", "worker")
PARAM_PREFIX = "param."
#: Parquet schema metadata key listing columns stored as JSON text (values pyarrow cannot type).
JSON_COLUMNS_META = b"marsbullet.json_columns"


# -- files -------------------------------------------------------------------------------------


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# -- columns -----------------------------------------------------------------------------------


def flatten(record: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts become dotted column names: ``{"a": {"b": 1}}`` -> ``{"a.b": 1}``."""
    out: dict[str, Any] = {}
    for name, value in record.items():
        column = f"{prefix}{name}"
        if isinstance(value, dict) and value:
            out.update(flatten(value, column + "."))
        else:
            out[column] = value
    return out


def is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def run_row(task: Task, outcome: Outcome) -> dict[str, Any]:
    """The flat row of one run: identity columns, ``param.*`` and the flattened record."""
    row: dict[str, Any] = {
        "key": task.key,
        "command": task.command,
        "seed": task.seed,
        "status": outcome.status,
        "error": outcome.error,
        "elapsed_s": outcome.elapsed_s,
        "cpu_s": outcome.cpu_s,
        "worker": outcome.worker,
    }
    if outcome.output_error:  # only then: the layout of every other run stays as it was
        row["output_error"] = outcome.output_error
    row.update(flatten(task.params, PARAM_PREFIX))
    for column, value in flatten(outcome.record or {}).items():
        # A record field named like an identity column is kept, under "record.".
        name = f"record.{column}" if column in row else column
        row[name] = value
    return row


def row_table(row: dict[str, Any]) -> pa.Table:
    """One-row Arrow table; values Arrow cannot type (mixed lists, ...) are kept as JSON text."""
    arrays, names, as_json = [], [], []
    for name, value in row.items():
        try:
            array = pa.array([value])
        except (pa.ArrowInvalid, pa.ArrowTypeError, OverflowError):
            array = pa.array([json.dumps(value, allow_nan=False)])
            as_json.append(name)
        arrays.append(array)
        names.append(name)
    table = pa.Table.from_arrays(arrays, names=names)
    return table.replace_schema_metadata(
        {JSON_COLUMNS_META: json.dumps(as_json, allow_nan=False).encode()}
    )


def table_bytes(table: pa.Table) -> bytes:
    sink = io.BytesIO()
    pq.write_table(table, sink, compression="zstd")
    return sink.getvalue()


def summary_row(task: Task, outcome: Outcome) -> dict[str, Any]:
    """The summary-table row of a run: scalar columns, every parameter, the error's last line."""
    row = {}
    for name, value in run_row(task, outcome).items():
        if is_scalar(value):
            row[name] = value
        elif name.startswith(PARAM_PREFIX):  # keep every parameter, to group by
            row[name] = canonical_json(value)
    if row["error"]:
        row["error"] = row["error"].strip().splitlines()[-1]
    return row


def from_commit(commit: dict[str, Any]) -> tuple[Task, Outcome]:
    """The task and outcome a commit record describes."""
    task = Task(
        commit["key"], commit["command"], commit["module"], commit["params"], commit["seed"]
    )
    outcome = Outcome(
        commit["key"],
        commit["status"],
        commit["record"],
        commit["error"],
        commit["elapsed_s"],
        commit["cpu_s"],
        commit["worker"],
        commit.get("output_error"),
    )
    return task, outcome


# -- versions and inputs -----------------------------------------------------------------------


def versions() -> dict[str, str]:
    """Versions that decide what a run computes (recorded in the manifest)."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("marsbullet", "numpy", "scipy", "pybullet", "pydantic", "pyarrow", "pandas"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


# -- the store ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunState:
    """``state``: finished | missing | partial (Parquet without commit) | corrupt.
    ``commit`` is the verified commit record of a finished run."""

    key: str
    state: str
    status: str | None = None
    reason: str | None = None
    commit: dict[str, Any] | None = field(default=None, repr=False, compare=False)


class ResultStore:
    """A sweep's results directory (see the module docstring for the layout)."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.runs_dir = self.root / "runs"
        self.manifest_path = self.root / "manifest.jsonl"

    # paths
    def _base(self, key: str) -> Path:
        return self.runs_dir / key[:2] / key

    def json_path(self, key: str) -> Path:
        return self._base(key).with_suffix(".json")

    def parquet_path(self, key: str) -> Path:
        return self._base(key).with_suffix(".parquet")

    def create(self) -> None:
        self.runs_dir.mkdir(parents=True, exist_ok=True)

    def lock(self) -> Any:
        """Hold an exclusive lock on the store (released on exit, even after ``kill -9``).

        Returns the open lock file; keep it referenced for as long as the sweep runs.
        """
        import fcntl

        self.root.mkdir(parents=True, exist_ok=True)
        fh = open(self.root / ".lock", "a+")  # held open for the whole sweep
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise InputError("--out", f"another sweep is writing into {self.root}") from None
        return fh

    def clean_temporaries(self) -> int:
        """Remove temporary files a killed writer left behind (never a committed file)."""
        removed = 0
        # older versions wrote traces as <key>.npz.part before the rename
        for tmp in (*self.root.glob("**/.*.tmp-*"), *self.root.glob("traces/*.part")):
            if tmp.is_file():
                tmp.unlink(missing_ok=True)
                removed += 1
        return removed

    # writing
    def write(self, task: Task, outcome: Outcome) -> None:
        """Commit one run: Parquet first, then the JSON commit record that vouches for it."""
        if outcome.key != task.key:
            raise ValueError(f"outcome {outcome.key} does not belong to task {task.key}")
        data = table_bytes(row_table(run_row(task, outcome)))
        # The directory is synced once, after the commit file: if a power cut kept the commit's
        # rename but lost the Parquet one, the checksum check sees it and the run is redone.
        atomic_write(self.parquet_path(task.key), data, sync_dir=False)
        commit = {
            "format": FORMAT,
            "key": task.key,
            "command": task.command,
            "module": task.module,
            "params": task.params,
            "seed": task.seed,
            "status": outcome.status,
            "error": outcome.error,
            "elapsed_s": outcome.elapsed_s,
            "cpu_s": outcome.cpu_s,
            "worker": outcome.worker,
            "finished_at": now(),
            "record": outcome.record,
            "parquet_sha256": _sha256(data),
        }
        if outcome.output_error:
            commit["output_error"] = outcome.output_error
        commit["sha256"] = _sha256(canonical_json(commit).encode("utf-8"))
        atomic_write(self.json_path(task.key), (canonical_json(commit) + "\n").encode("utf-8"))

    # reading
    def read_commit(self, key: str) -> dict[str, Any]:
        """The verified commit record of ``key``; ValueError if missing, damaged or mismatched."""
        path = self.json_path(key)
        try:
            commit = json.loads(path.read_bytes().decode("utf-8"))
        except FileNotFoundError:
            raise
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise ValueError(f"unreadable commit record: {exc}") from None
        if not isinstance(commit, dict) or commit.get("key") != key:
            raise ValueError("commit record names another run")
        claimed = commit.pop("sha256", None)
        if claimed != _sha256(canonical_json(commit, strict=False).encode("utf-8")):
            raise ValueError("commit record checksum mismatch")
        try:
            data = self.parquet_path(key).read_bytes()
        except FileNotFoundError:
            raise ValueError("Parquet file missing") from None
        if _sha256(data) != commit.get("parquet_sha256"):
            raise ValueError("Parquet checksum mismatch")
        return commit

    def state(self, key: str) -> RunState:
        if not self.json_path(key).exists():
            partial = self.parquet_path(key).exists()
            return RunState(key, "partial" if partial else "missing")
        try:
            commit = self.read_commit(key)
        except (ValueError, FileNotFoundError) as exc:
            return RunState(key, "corrupt", reason=str(exc))
        return RunState(key, "finished", status=commit["status"], commit=commit)

    def keys(self) -> list[str]:
        """Keys of every run with a commit file in the store (sorted)."""
        if not self.runs_dir.is_dir():
            return []
        return sorted(p.stem for p in self.runs_dir.glob("*/*.json"))

    def commits(self, keys: Iterable[str] | None = None) -> Iterator[dict[str, Any]]:
        """Verified commit records (damaged ones are skipped; ``state`` says why)."""
        for key in self.keys() if keys is None else keys:
            try:
                yield self.read_commit(key)
            except (ValueError, FileNotFoundError):
                continue

    # manifest
    def append_manifest(self, entry: dict[str, Any]) -> None:
        """Append one JSON line (after completing a line a killed writer may have cut short)."""
        self.root.mkdir(parents=True, exist_ok=True)
        line = json.dumps(entry, sort_keys=True, allow_nan=False) + "\n"
        with open(self.manifest_path, "ab+") as fh:
            fh.seek(0, os.SEEK_END)
            if fh.tell() > 0:
                fh.seek(-1, os.SEEK_END)
                if fh.read(1) != b"\n":
                    line = "\n" + line
            fh.write(line.encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())

    def manifest(self) -> list[dict[str, Any]]:
        """Manifest entries (a line cut short by a kill is skipped)."""
        if not self.manifest_path.exists():
            return []
        entries = []
        for line in self.manifest_path.read_text(encoding="utf-8").splitlines():
            try:
                entries.append(json.loads(line))
            except ValueError:
                continue
        return entries

    def save_sweep_file(self, text: str) -> str:
        """Keep a verbatim copy of a sweep file; returns its SHA-256."""
        digest = _sha256(text.encode("utf-8"))
        path = self.root / "sweeps" / f"{digest[:16]}.toml"
        if not path.exists():
            atomic_write(path, text.encode("utf-8"))
        return digest

    # tables
    def summary_rows(self, keys: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Summary rows of the verified runs among ``keys`` (default: the whole store)."""
        return [summary_row(*from_commit(commit)) for commit in self.commits(keys)]

    def write_summary(self, known: dict[str, dict[str, Any]] | None = None) -> Path:
        """Rebuild ``summary.parquet`` and ``summary.csv`` from the committed runs.

        ``known`` maps keys to rows the caller already has (verified this session); only the
        other runs of the store are read back.
        """
        import pandas as pd

        known = known or {}
        rows = list(known.values())
        rows += self.summary_rows(k for k in self.keys() if k not in known)
        frame = summary_frame(rows)
        if frame.empty:
            frame = pd.DataFrame(columns=list(ID_COLUMNS))
        frame = frame.sort_values(["command", "key"], kind="stable").reset_index(drop=True)
        sink = io.BytesIO()
        frame.to_parquet(sink, index=False)
        atomic_write(self.root / "summary.parquet", sink.getvalue())
        atomic_write(self.root / "summary.csv", frame.to_csv(index=False).encode("utf-8"))
        return self.root / "summary.parquet"


def summary_frame(rows: list[dict[str, Any]]):
    """Summary rows as a DataFrame whose columns each hold one type: scalars of mixed types (a
    parameter that is ``true`` in one run and ``"data"`` in another) become text, with
    ``true``/``false``/numbers spelt as in JSON. Parquet cannot store a mixed column, and
    grouping or sorting on one fails."""
    import pandas as pd

    frame = pd.DataFrame(rows)
    for name in frame.columns:
        column = frame[name]
        if not pd.api.types.is_object_dtype(column):
            continue
        if len({type(v) for v in column if not pd.isna(v)}) > 1:
            frame[name] = column.map(
                lambda v: v if pd.isna(v) or isinstance(v, str) else canonical_json(v)
            )
    return frame


def plain(value: Any) -> Any:
    """Plain Python lists from what Arrow hands back (nested lists come as arrays of arrays)."""
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        value = value.tolist() if hasattr(value, "tolist") else value
        return [plain(v) for v in value] if isinstance(value, (list, tuple)) else value
    return value


def load_runs(root: str | os.PathLike[str], columns: list[str] | None = None):
    """All finished runs of a store as one pandas DataFrame, list-valued series included.

    Reads the per-run Parquet files (only verified ones); ``columns`` restricts what is read.
    Series come back as numpy arrays in object cells; JSON-text columns are decoded.
    """
    import pandas as pd

    store = ResultStore(root)
    tables = []
    for commit in store.commits():
        path = store.parquet_path(commit["key"])
        table = pq.read_table(path)
        if columns is not None:
            table = table.select([c for c in columns if c in table.column_names])
        tables.append(table)
    if not tables:
        return pd.DataFrame(columns=columns or list(ID_COLUMNS))
    json_columns: set[str] = set()
    for t in tables:
        meta = t.schema.metadata or {}
        json_columns.update(json.loads(meta.get(JSON_COLUMNS_META, b"[]")))
    merged = pa.concat_tables(
        [t.replace_schema_metadata(None) for t in tables], promote_options="permissive"
    )
    frame = merged.to_pandas()
    for name in json_columns & set(frame.columns):
        frame[name] = [json.loads(v) if isinstance(v, str) else v for v in frame[name]]
    for name in frame.columns:
        if name.startswith(PARAM_PREFIX) and frame[name].dtype == object:
            # List-valued parameters as canonical JSON text, as in the summary: groupable.
            frame[name] = [
                v if is_scalar(v) else canonical_json(plain(v), strict=False) for v in frame[name]
            ]
    return frame


def load_summary(root: str | os.PathLike[str]):
    """The summary table (one row per run, scalar columns) as a pandas DataFrame."""
    return summary_frame(ResultStore(root).summary_rows())
