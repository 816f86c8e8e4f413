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
#: Columns holding the SHA-256 of each input file a run's parameters name (``content.map``).
CONTENT_PREFIX = "content."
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
    for name, digest in sorted(task.content.items()):  # the input files' content, when any
        row[f"{CONTENT_PREFIX}{name}"] = digest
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


def parquet_row(data: bytes) -> dict[str, Any]:
    """The one row of a run's Parquet file, JSON-text columns decoded."""
    # one tiny table: a single thread reads it several times faster than the thread pool
    table = pq.ParquetFile(io.BytesIO(data)).read(use_threads=False)
    if table.num_rows != 1:
        raise ValueError(f"Parquet file holds {table.num_rows} rows, not 1")
    meta = table.schema.metadata or {}
    as_json = set(json.loads(meta.get(JSON_COLUMNS_META, b"[]")))
    row = table.to_pylist()[0]
    return {k: json.loads(v) if k in as_json and isinstance(v, str) else v for k, v in row.items()}


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):  # Arrow structs fill absent keys with None
        return all(_same(a.get(k), b.get(k)) for k in a.keys() | b.keys())
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) or isinstance(b, float):
        return isinstance(a, (int, float)) and isinstance(b, (int, float)) and float(a) == float(b)
    return a == b


def row_mismatch(expected: dict[str, Any], stored: dict[str, Any]) -> str | None:
    """The first column where a run's Parquet row differs from the row its commit record gives
    (None if they agree): what the commit claims must be what the Parquet file holds."""
    for name in sorted(expected.keys() | stored.keys()):
        if name not in expected or name not in stored:
            return name
        if not _same(expected[name], stored[name]):
            return name
    return None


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
        commit["key"],
        commit["command"],
        commit["module"],
        commit["params"],
        commit["seed"],
        content=commit.get("content") or {},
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


def source_fingerprint() -> str:
    """SHA-256 (16 hex digits) of the installed package's Python sources and data files and of
    its shipped assets: a code change that a version number does not show (an editable
    install, a work tree) changes it; the same files give the same fingerprint in a source
    checkout and in a wheel (the assets are hashed by their path below the assets folder).
    A run's key does not carry it, so a store resumed on changed code keeps its finished runs;
    the sweep runner says so when the fingerprint differs (:func:`source_changes`). Run
    commands loaded from outside the package are not covered. "unknown" if a file cannot be
    read."""
    import marsbullet
    from marsbullet.core.assets import assets_root

    try:
        package = Path(marsbullet.__file__).resolve().parent
        assets = assets_root().resolve()
        digest = hashlib.sha256()
        for prefix, root, skip in (("marsbullet", package, assets), ("assets", assets, None)):
            for path in sorted(root.rglob("*")):
                if path.suffix not in _SOURCE_SUFFIXES or not path.is_file():
                    continue
                if skip is not None and path.is_relative_to(skip):
                    continue  # a wheel's assets live in the package: hashed as assets
                digest.update(f"{prefix}/{path.relative_to(root).as_posix()}".encode())
                digest.update(_sha256(path.read_bytes()).encode())
    except OSError:
        return "unknown"
    return digest.hexdigest()[:16]


_SOURCE_SUFFIXES = (".py", ".json", ".urdf", ".npz", ".npy", ".toml", ".obj", ".stl")


def source_changes(entries: list[dict[str, Any]], current: str) -> list[str]:
    """Source fingerprints of earlier starts of a store (its manifest ``entries``) other than
    ``current``, oldest first: finished runs there may have been made by other code."""
    seen: list[str] = []
    for entry in entries:
        if entry.get("event") != "start":
            continue
        fp = (entry.get("versions") or {}).get("marsbullet_source")
        if isinstance(fp, str) and fp != current and fp not in seen:
            seen.append(fp)
    return seen


def versions() -> dict[str, str]:
    """Versions that decide what a run computes (recorded in the manifest)."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    out["marsbullet_source"] = source_fingerprint()
    for dist in ("marsbullet", "numpy", "scipy", "pybullet", "pydantic", "pyarrow", "pandas"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def now() -> str:
    # microseconds: which of two runs of one configuration is the later decides what is current
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="microseconds")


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

    def check_layout(self) -> None:
        """Every fixed path of the store that exists is what the store puts there (a file or a
        folder); InputError naming ``--out`` otherwise, before any run: a run could be
        computed and then not be committed."""
        files = (self.manifest_path, self.root / "summary.parquet", self.root / "summary.csv")
        for path in files:
            if path.exists() and not path.is_file():
                raise InputError("--out", f"{path} should be a file: move it away")
        for path in (self.runs_dir, self.root / "sweeps", self.root / "traces"):
            if path.exists() and not path.is_dir():
                raise InputError("--out", f"{path} should be a folder: move it away")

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
        if task.content:
            commit["content"] = task.content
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
        try:
            task, outcome = from_commit(commit)
            differs = row_mismatch(run_row(task, outcome), parquet_row(data))
        except (KeyError, TypeError, ValueError, pa.ArrowException) as exc:
            raise ValueError(f"commit record unusable: {exc}") from None
        if differs:  # an edited commit record, its checksum recomputed: do not trust either
            raise ValueError(f"commit record and Parquet row disagree on {differs!r}")
        return commit

    def state(self, key: str) -> RunState:
        for path in (self.json_path(key), self.parquet_path(key)):
            if path.exists() and not path.is_file():  # could never be committed over
                raise InputError("--out", f"{path} should be a file: move it away")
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
        # never a dotfile: temporary names of writers (pathlib's "*" matches them)
        return sorted(p.stem for p in self.runs_dir.glob("*/*.json") if not p.name.startswith("."))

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

    def manifest(self, warnings: list[str] | None = None) -> list[dict[str, Any]]:
        """Manifest entries. A line that is not a JSON object is skipped; unless it is the last
        line cut short by a kill, ``warnings`` gets a line naming it."""
        if not self.manifest_path.is_file():
            return []
        entries = []
        data = self.manifest_path.read_bytes()
        lines = data.split(b"\n")
        for number, raw in enumerate(lines, start=1):
            if not raw.strip():
                continue
            try:
                entry = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, ValueError, RecursionError) as exc:
                entry, why = None, str(exc)
            else:
                why = "not a JSON object"
            if isinstance(entry, dict):
                entries.append(entry)
            elif warnings is not None and not (number == len(lines) and not data.endswith(b"\n")):
                warnings.append(f"{self.manifest_path} line {number} skipped: {why}"[:300])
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
        """Summary rows of the verified runs among ``keys`` (default: the whole store); runs
        superseded by a run of the same configuration on changed input files are left out."""
        return current_rows(
            [(summary_row(*from_commit(c)), c.get("finished_at", "")) for c in self.commits(keys)]
        )[0]

    def current_commits(self) -> tuple[list[dict[str, Any]], int]:
        """Verified commit records of the store, the superseded ones left out (see
        :func:`current_rows`), and how many were left out."""
        commits = list(self.commits())
        rows, dropped = current_rows(
            [(summary_row(*from_commit(c)), c.get("finished_at", "")) for c in commits]
        )
        keep = {row["key"] for row in rows}
        return [c for c in commits if c["key"] in keep], dropped

    def write_summary(self, known: dict[str, dict[str, Any]] | None = None) -> Path:
        """Rebuild ``summary.parquet`` and ``summary.csv`` from the committed runs.

        ``known`` maps keys to rows the caller already has (verified this session); only the
        other runs of the store are read back.
        """
        import pandas as pd

        known = known or {}
        entries = [(row, KNOWN) for row in known.values()]
        for c in self.commits(k for k in self.keys() if k not in known):
            entries.append((summary_row(*from_commit(c)), c.get("finished_at", "")))
        rows, _ = current_rows(entries)
        frame = summary_frame(rows)
        if frame.empty:
            frame = pd.DataFrame(columns=list(ID_COLUMNS))
        frame = frame.sort_values(["command", "key"], kind="stable").reset_index(drop=True)
        sink = io.BytesIO()
        frame.to_parquet(sink, index=False)
        atomic_write(self.root / "summary.parquet", sink.getvalue())
        atomic_write(self.root / "summary.csv", frame.to_csv(index=False).encode("utf-8"))
        return self.root / "summary.parquet"


#: Rank of this session's own runs in :func:`current_rows`: above any ``finished_at``.
KNOWN = "\uffff"


def configuration(row: dict[str, Any]) -> tuple:
    """What a summary row is a run of: command, seed and every parameter, input content aside."""
    params = sorted((k, repr(v)) for k, v in row.items() if k.startswith(PARAM_PREFIX))
    return (row["command"], row["seed"], tuple(params))


def current_rows(entries: list[tuple[dict[str, Any], str]]) -> tuple[list[dict[str, Any]], int]:
    """One row per configuration (:func:`configuration`): where a map file changed and the runs
    on it were redone, the store holds both contents under one configuration; only the latest
    (``rank``: this session's runs, else the newest ``finished_at``) is a current result. The
    older ones stay on disk; returns the rows and how many were superseded."""
    best: dict[tuple, tuple[dict[str, Any], str]] = {}
    for row, rank in entries:
        ident = configuration(row)
        if ident not in best or rank > best[ident][1]:
            best[ident] = (row, rank)
    return [row for row, _ in best.values()], len(entries) - len(best)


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
    for commit in store.current_commits()[0]:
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
    """The summary table (one row per current run, scalar columns) as a pandas DataFrame;
    ``frame.attrs["superseded"]``: runs left out because a later run replaced them."""
    store = ResultStore(root)
    commits = list(store.commits())
    rows, dropped = current_rows(
        [(summary_row(*from_commit(c)), c.get("finished_at", "")) for c in commits]
    )
    frame = summary_frame(rows)
    frame.attrs["superseded"] = dropped
    return frame
