"""What one run is, and the deterministic key it is stored under.

A run is a registered command, its parameters and its seed (:class:`RunSpec`). Before it is sent to
a worker it is resolved into a :class:`Task`: the parameters are validated against the command's
``Params`` and dumped back in full (defaults included, JSON types), so the key does not depend on
how a sweep file spelt them, and the task carries the *module path* of the command, so a worker
never needs the parent's view of the registry (test-only or plug-in commands work in spawned
processes and on Dask workers alike).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

from marsbullet.core.config import validate
from marsbullet.core.errors import InputError
from marsbullet.runs import EXTRA_COMMANDS_ENV, check_seed, dumps, get_command

__all__ = ["EXTRA_COMMANDS_ENV", "RunSpec", "Task", "make_task", "make_tasks", "resolve_command"]

#: Version of the key derivation; bump only if the canonical form changes.
KEY_VERSION = 1


@dataclass(frozen=True)
class RunSpec:
    """One run: a registered command, its parameters and its seed."""

    command: str
    params: dict[str, Any] = field(default_factory=dict)
    seed: int = 0


@dataclass(frozen=True)
class Task:
    """A validated run, ready for a worker: picklable, small, self-contained."""

    key: str
    command: str
    module: str
    params: dict[str, Any]
    seed: int
    trace_dir: str | None = None  # keep a trace of the run as <trace_dir>/<key>.npz
    #: parameter -> SHA-256 of the file it names (a map given by path): part of the key, stored
    #: in the commit record, and checked again by the worker before it runs
    content: dict[str, str] = field(default_factory=dict)


def canonical_json(value: Any, strict: bool = True) -> str:
    """One spelling of a JSON value: sorted keys, no spaces; NaN/Infinity raise ValueError.

    ``strict=False`` only to re-read what older versions wrote (they spelt NaN as ``NaN``).
    """
    if strict:
        return dumps(value, ensure_ascii=False)
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def run_key(
    command: str, params: dict[str, Any], seed: int, content: dict[str, str] | None = None
) -> str:
    """Deterministic store key: SHA-256 of command, canonical params, seed and the content hash
    of every input file the params name (32 hex digits). Runs that name no file (canonical and
    generated maps) have the key they always had."""
    body: dict[str, Any] = {"v": KEY_VERSION, "command": command, "params": params, "seed": seed}
    if content:
        body["content"] = content
    payload = canonical_json(body)
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:32]


def _plain_zero(value: Any) -> Any:
    """-0.0 -> 0.0 everywhere: the same number is the same run (one key, one row)."""
    if isinstance(value, float) and value == 0.0:
        return 0.0
    if isinstance(value, list):
        return [_plain_zero(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain_zero(v) for k, v in value.items()}
    return value


def input_content(module: ModuleType, params: Any) -> dict[str, str]:
    """Parameter -> SHA-256 of each input file ``params`` name (the command's optional
    ``input_files(params)``: a map by path, a URDF, ...)."""
    from marsbullet.core.paths import file_sha256

    fn = getattr(module, "input_files", None)
    files = fn(params) if callable(fn) else {}
    return {name: file_sha256(path, name) for name, path in sorted(files.items())}


def resolve_command(name: str) -> tuple[str, ModuleType]:
    """Module path and module of run command ``name`` (see :func:`marsbullet.runs.get_command`)."""
    command = get_command(name)
    return command.path, command.module


def make_task(spec: RunSpec, module_path: str, module: ModuleType) -> Task:
    """Validate ``spec`` (InputError naming the field) and freeze it into a Task."""
    seed = check_seed(spec.seed)
    model = validate(module.Params, dict(spec.params))
    params = _plain_zero(model.model_dump(mode="json"))
    if validate(module.Params, params) != model:  # workers rebuild Params from this dict
        raise InputError("params", f"{module_path}.Params does not survive a JSON round trip")
    content = input_content(module, model)
    return Task(
        key=run_key(spec.command, params, seed, content),
        command=spec.command,
        module=module_path,
        params=params,
        seed=seed,
        content=content,
    )


def make_tasks(specs: list[RunSpec]) -> list[Task]:
    """Tasks for ``specs``, resolving each command once."""
    modules: dict[str, tuple[str, ModuleType]] = {}
    tasks = []
    for spec in specs:
        if spec.command not in modules:
            modules[spec.command] = resolve_command(spec.command)
        tasks.append(make_task(spec, *modules[spec.command]))
    return tasks
