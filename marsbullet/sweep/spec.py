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
import importlib
import json
import os
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

from marsbullet.core.config import validate
from marsbullet.core.errors import InputError
from marsbullet.runs import REGISTRY

#: Extra run commands, ``name=package.module`` separated by commas, for plug-ins and tests
#: (the module must expose ``Params`` and ``run`` like any registered command).
EXTRA_COMMANDS_ENV = "MARSBULLET_RUN_COMMANDS"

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


def canonical_json(value: Any) -> str:
    """One spelling of a JSON value: sorted keys, no spaces (NaN allowed, as Python writes it)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def run_key(command: str, params: dict[str, Any], seed: int) -> str:
    """Deterministic store key: SHA-256 of command, canonical params and seed (32 hex digits)."""
    payload = canonical_json({"v": KEY_VERSION, "command": command, "params": params, "seed": seed})
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:32]


def command_table() -> dict[str, str]:
    """Registered commands plus those named in ``$MARSBULLET_RUN_COMMANDS``."""
    table = dict(REGISTRY)
    extra = os.environ.get(EXTRA_COMMANDS_ENV, "").strip()
    for item in filter(None, (part.strip() for part in extra.split(","))):
        name, sep, module = item.partition("=")
        if not sep or not name.strip() or not module.strip():
            raise InputError(EXTRA_COMMANDS_ENV, f"expected name=package.module, got {item!r}")
        table[name.strip()] = module.strip()
    return table


def resolve_command(name: str) -> tuple[str, ModuleType]:
    """Module path and module of run command ``name`` (InputError if unknown)."""
    table = command_table()
    if not isinstance(name, str) or name not in table:
        known = ", ".join(sorted(table))
        raise InputError("command", f"unknown run command {name!r}; known: {known}")
    path = table[name]
    try:
        module = importlib.import_module(path)
    except ModuleNotFoundError as exc:
        if exc.name and path.startswith(exc.name):
            raise InputError("command", f"run command {name!r} is not built yet ({path})") from None
        raise
    if not hasattr(module, "Params") or not callable(getattr(module, "run", None)):
        raise InputError("command", f"{path} does not define Params and run(params, seed)")
    return path, module


def make_task(spec: RunSpec, module_path: str, module: ModuleType) -> Task:
    """Validate ``spec`` (InputError naming the field) and freeze it into a Task."""
    if not isinstance(spec.seed, int) or isinstance(spec.seed, bool) or spec.seed < 0:
        raise InputError("seed", f"must be a non-negative integer, got {spec.seed!r}")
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
