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


def canonical_json(value: Any, strict: bool = True) -> str:
    """One spelling of a JSON value: sorted keys, no spaces; NaN/Infinity raise ValueError.

    ``strict=False`` only to re-read what older versions wrote (they spelt NaN as ``NaN``).
    """
    if strict:
        return dumps(value, ensure_ascii=False)
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def run_key(command: str, params: dict[str, Any], seed: int) -> str:
    """Deterministic store key: SHA-256 of command, canonical params and seed (32 hex digits)."""
    payload = canonical_json({"v": KEY_VERSION, "command": command, "params": params, "seed": seed})
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:32]


def resolve_command(name: str) -> tuple[str, ModuleType]:
    """Module path and module of run command ``name`` (see :func:`marsbullet.runs.get_command`)."""
    command = get_command(name)
    return command.path, command.module


def make_task(spec: RunSpec, module_path: str, module: ModuleType) -> Task:
    """Validate ``spec`` (InputError naming the field) and freeze it into a Task."""
    check_seed(spec.seed)
    model = validate(module.Params, dict(spec.params))
    params = model.model_dump(mode="json")
    if validate(module.Params, params) != model:  # workers rebuild Params from this dict
        raise InputError("params", f"{module_path}.Params does not survive a JSON round trip")
    return Task(
        key=run_key(spec.command, params, spec.seed),
        command=spec.command,
        module=module_path,
        params=params,
        seed=spec.seed,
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
