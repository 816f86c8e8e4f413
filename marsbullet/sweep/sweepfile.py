"""Sweep files: parameters × seeds for any run command, in TOML, validated strictly.

.. code-block:: toml

    name = "exploration"              # optional: label for reports
    description = "Figs 2-3, Table I" # optional
    command = "explore"               # any registered run command
    seeds = 20                        # 0..19; or a list [0, 5, 9]; or {start = 100, count = 20}
    timeout = 900                     # optional: seconds per run (the CLI's --timeout wins)
    metrics = ["movement_per_cell"]   # optional: what the study is about (reported first)

    [fixed]                           # optional: parameters held constant
    steps = 4000

    [grid]                            # optional: Cartesian product of these lists
    map = ["rugged", "flat"]
    robots = [1, 2, 3, 4, 5]

    [[cases]]                         # optional: explicit combinations, each crossed with [grid]
    strategy = "base"
    connection_time = 40.0
    seeds = [3]                       # optional: this case's own seeds (instead of the file's)

Every combination is ``fixed | case | grid point``; a key given twice across the sections is an
error, as is any unknown key (top level or parameter). Every combination is validated against the
command's ``Params`` before anything runs, and errors name the section and key
(``grid.robots``). A case with its own ``seeds`` (any form the top-level key takes) runs at those
seeds only: a study whose parameters depend on the seed (devils drawn per seed) is a list of
cases, each at its seed. Beyond ``Params``, each distinct parameter set then goes through the
command's own pre-run checks (``check``: map files and their size, spawn cells, waypoints on the
map, physics limits), so a sweep that could only fail run by run fails before it starts. A sweep
holds at most :data:`MAX_RUNS` runs, counted before any is expanded in memory. The run order is
cases × grid (file order) × seeds.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from marsbullet.core.config import check_depth
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import MAX_SEED
from marsbullet.sweep.spec import RunSpec, Task, canonical_json, make_task, resolve_command

#: Most runs of one sweep file: each is a task in memory (and a pair of files in the store).
MAX_RUNS = 100_000
#: Largest sweep file [bytes]: the shipped ones are under 2 KB.
MAX_FILE_BYTES = 4 * 1024**2

TOP_LEVEL = (
    "name",
    "description",
    "command",
    "seeds",
    "timeout",
    "metrics",
    "fixed",
    "grid",
    "cases",
)


@dataclass(frozen=True)
class Sweep:
    """A parsed, validated sweep file."""

    name: str
    description: str
    command: str
    module: str
    seeds: tuple[int, ...]
    combos: tuple[dict[str, Any], ...]
    swept: tuple[str, ...]  # parameter names that take more than one value
    timeout: float | None
    text: str
    path: str
    tasks: tuple[Task, ...]
    #: Metrics (or series) the study is about: ``marsbullet report`` shows them first.
    metrics: tuple[str, ...] = ()

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()


def _seeds(value: Any) -> tuple[int, ...]:
    def ok(n: Any) -> bool:  # a store keeps seeds as signed 64-bit integers
        return isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= MAX_SEED

    if ok(value) and value > 0:
        if value > MAX_RUNS:
            raise InputError("seeds", f"{value} seeds: a sweep holds at most {MAX_RUNS} runs")
        return tuple(range(value))
    if isinstance(value, list) and value and all(ok(n) for n in value):
        if len(set(value)) != len(value):
            raise InputError("seeds", "seeds repeat: every run must appear once")
        return tuple(value)
    if isinstance(value, dict):
        unknown = set(value) - {"start", "count"}
        if unknown:
            raise InputError(f"seeds.{sorted(unknown)[0]}", "unknown key (expected start, count)")
        start, count = value.get("start", 0), value.get("count")
        if not ok(start):
            raise InputError("seeds.start", "must be an integer in 0..2**63-1")
        if not ok(count) or count == 0:
            raise InputError("seeds.count", "must be a positive integer")
        if count > MAX_RUNS:
            raise InputError("seeds.count", f"{count} seeds: a sweep holds at most {MAX_RUNS} runs")
        if start + count - 1 > MAX_SEED:
            raise InputError("seeds.count", "the last seed would be above 2**63-1")
        return tuple(range(start, start + count))
    raise InputError(
        "seeds", "expected a positive count, a list of integers in 0..2**63-1, or {start, count}"
    )


_BARE_KEY = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def toml_value(value: Any) -> str:
    """``value`` (JSON-like: bool, int, float, str, list, dict) spelt as TOML; ValueError for
    None or another type (TOML has no null: leave the parameter out for its default)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return ("-inf" if value < 0 else "inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise ValueError(f"no TOML spelling for {value!r}")


def toml_key(key: str) -> str:
    return key if key and set(key) <= _BARE_KEY else json.dumps(key, ensure_ascii=False)


def cases_text(name: str, runs: Sequence[RunSpec], timeout: float | None = None) -> str:
    """A sweep file of exactly ``runs`` (one command): each run a ``[[cases]]`` entry at its
    own seed, in order. For studies whose parameters are drawn per seed; the store keeps the
    file, so a study run this way is resumed like any sweep."""
    commands = {r.command for r in runs}
    if len(commands) != 1:
        raise ValueError(f"one command per sweep file, got {sorted(commands)}")
    head = [f"name = {toml_value(name)}", f"command = {toml_value(runs[0].command)}"]
    if timeout is not None:
        head.append(f"timeout = {toml_value(float(timeout))}")
    parts = ["\n".join(head) + "\n"]
    for r in runs:
        lines = ["[[cases]]", f"seeds = [{int(r.seed)}]"]
        lines += [f"{toml_key(k)} = {toml_value(v)}" for k, v in r.params.items()]
        parts.append("\n".join(lines) + "\n")
    return "\n".join(parts)


def _metrics(value: Any) -> tuple[str, ...]:
    # names only: which metrics a record holds is known after the runs (the report warns then)
    if not isinstance(value, list) or not all(isinstance(m, str) and m.strip() for m in value):
        raise InputError("metrics", "expected a list of metric names")
    if any(unicodedata.category(c) in ("Cc", "Cf") for m in value for c in m):
        raise InputError("metrics", "holds control characters (e.g. terminal escape codes)")
    if len(set(value)) != len(value):
        raise InputError("metrics", "a metric is named twice")
    return tuple(value)


def _table(doc: dict[str, Any], name: str) -> dict[str, Any]:
    value = doc.get(name, {})
    if not isinstance(value, dict):
        raise InputError(name, "expected a table of parameters")
    return value


def parse_sweep(text: str, path: str = "<sweep>") -> Sweep:
    """Parse and validate sweep-file ``text`` (InputError naming the offending key)."""
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark, as some editors save
    check_depth(text, path)  # tomllib recurses per level: refuse deep nesting before parsing
    try:
        doc = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise InputError(path, f"not valid TOML: {exc}") from None
    for key in doc:
        if key not in TOP_LEVEL:
            raise InputError(key, f"unknown key in sweep file (known: {', '.join(TOP_LEVEL)})")
    if "command" not in doc:
        raise InputError("command", "missing: name the run command to sweep")
    command = doc["command"]
    module_path, module = resolve_command(command)

    name = doc.get("name", Path(path).stem)
    description = doc.get("description", "")
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str):
            raise InputError(key, "expected a string")
        if any(unicodedata.category(c) in ("Cc", "Cf") for c in value if c not in "\n\t"):
            # printed in progress bars and reports: no terminal escape codes
            raise InputError(key, "holds control characters (e.g. terminal escape codes)")
    seeds = _seeds(doc.get("seeds", 1))
    timeout = doc.get("timeout")
    if timeout is not None and (
        isinstance(timeout, bool)
        or not isinstance(timeout, (int, float))
        or not math.isfinite(timeout)
        or timeout <= 0
    ):
        raise InputError("timeout", "expected a finite, positive number of seconds")

    metrics = _metrics(doc.get("metrics", []))
    fixed = _table(doc, "fixed")
    grid = _table(doc, "grid")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise InputError(f"grid.{key}", "expected a non-empty list of values")
    cases = doc.get("cases", [{}])
    if not isinstance(cases, list) or not cases or not all(isinstance(c, dict) for c in cases):
        raise InputError("cases", "expected an array of tables ([[cases]])")

    case_seeds = []  # per case: its own seeds, else the file's
    for i, case in enumerate(cases):
        if "seeds" not in case:
            case_seeds.append(seeds)
            continue
        case = cases[i] = dict(case)
        try:
            case_seeds.append(_seeds(case.pop("seeds")))
        except InputError as exc:
            raise InputError(f"cases[{i}].{exc.field}", exc.message) from None
    points = math.prod(len(v) for v in grid.values())
    total = points * sum(len(s) for s in case_seeds)
    if total > MAX_RUNS:
        where = "seeds" if len(seeds) > 1 and not grid else ("grid" if grid else "cases")
        raise InputError(where, f"{total} runs: a sweep holds at most {MAX_RUNS}")

    combos: list[dict[str, Any]] = []
    origin: list[dict[str, str]] = []
    combo_seeds: list[tuple[int, ...]] = []
    for i, case in enumerate(cases):
        for key in case:
            if key in fixed:
                raise InputError(f"cases[{i}].{key}", "also given in [fixed]")
            if key in grid:
                raise InputError(f"cases[{i}].{key}", "also given in [grid]")
        for key in grid:
            if key in fixed:
                raise InputError(f"grid.{key}", "also given in [fixed]")
        for point in itertools.product(*grid.values()):
            combo = {**fixed, **case, **dict(zip(grid, point, strict=True))}
            combos.append(combo)
            combo_seeds.append(case_seeds[i])
            origin.append(
                {
                    **{k: f"fixed.{k}" for k in fixed},
                    **{k: f"cases[{i}].{k}" for k in case},
                    **{k: f"grid.{k}" for k in grid},
                }
            )

    tasks: list[Task] = []
    seen: dict[str, int] = {}
    for combo, where, run_seeds in zip(combos, origin, combo_seeds, strict=True):
        for seed in run_seeds:
            try:
                task = make_task(RunSpec(command, combo, seed), module_path, module)
            except InputError as exc:
                top = exc.field.split(".")[0]
                field = where.get(top, exc.field)
                suffix = exc.field[len(top) :]
                raise InputError(field + suffix, f"{exc.message} (command {command!r})") from None
            if task.key in seen:
                raise InputError(
                    "grid" if grid else "cases",
                    f"the same run appears twice (params {combo}, seed {seed})",
                )
            seen[task.key] = len(tasks)
            tasks.append(task)

    _check_runs(command, module_path, tasks, combos, origin, [len(s) for s in combo_seeds])
    if any(s is not seeds for s in case_seeds):  # the seeds the file runs, in order
        seeds = tuple(dict.fromkeys(t.seed for t in tasks))

    swept = tuple(
        k
        for k in dict.fromkeys(k for c in combos for k in c)
        if len({_hashable(c.get(k)) for c in combos}) > 1
    )
    return Sweep(
        name=name,
        description=description,
        command=command,
        module=module_path,
        seeds=seeds,
        combos=tuple(combos),
        swept=swept,
        timeout=float(timeout) if timeout is not None else None,
        text=text,
        path=path,
        tasks=tuple(tasks),
        metrics=metrics,
    )


def _check_runs(
    command: str,
    module_path: str,
    tasks: list[Task],
    combos: list[dict[str, Any]],
    origin: list[dict[str, str]],
    n_seeds: list[int],
) -> None:
    """The command's pre-run ``check`` on every distinct parameter set (maps loaded once);
    an InputError names the sweep-file key it comes from and the run's parameters."""
    from marsbullet.core.config import validate
    from marsbullet.runs import RunCommand, load_module
    from marsbullet.terrain.maps import MapCache

    cmd = RunCommand(command, module_path, load_module(module_path))
    maps = MapCache()
    done: set[str] = set()
    first = 0  # each combination's first task (its runs are consecutive, one per seed)
    for combo, where, n in zip(combos, origin, n_seeds, strict=True):
        task, first = tasks[first], first + n
        key = canonical_json(task.params)
        if key in done:
            continue
        done.add(key)
        try:
            cmd.check(validate(cmd.model, task.params), maps)
        except InputError as exc:
            top = exc.field.split(".")[0]
            field = where.get(top, exc.field)
            shown = ", ".join(f"{k}={v!r}" for k, v in combo.items()) or "the defaults"
            raise InputError(
                field + exc.field[len(top) :],
                f"{exc.message} (command {command!r}, run with {shown})",
            ) from None


def _hashable(value: Any) -> Any:
    return repr(value)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate the sweep file at ``path``."""
    from marsbullet.core.paths import regular_input

    p = regular_input(path, str(path), "sweep file")  # a FIFO would block the read for ever
    if p.stat().st_size > MAX_FILE_BYTES:
        raise InputError(str(path), f"a sweep file is at most {MAX_FILE_BYTES // 1024**2} MB")
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(str(path), "sweep file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), f"cannot read sweep file: {exc}") from None
    return parse_sweep(text, str(path))
