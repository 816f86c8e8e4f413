"""Registry of run commands: the one resolver the CLI, sweeps, workers and tests share.

A run command is a module exposing

* ``Params`` — a :class:`marsbullet.core.config.StrictModel` of its inputs (seed excluded), and
* ``run(params: Params, seed: int) -> dict`` — one complete run, returning a JSON-able record
  (deterministic for a given seed; no wall-clock fields in grid-body output), and optionally
* ``summary(record) -> str`` — the human summary the CLI prints without ``--json``, and
* ``check(params, maps=None) -> None`` — the checks ``run`` makes after ``Params`` (map files and
  their shape, spawn cells, physics limits, a display for ``--gui``) without simulating: an
  :class:`InputError` naming the field if the run would fail on its input. A sweep calls it for
  every distinct parameter set before any run starts; ``maps`` is a cache of loaded maps
  (:class:`marsbullet.terrain.maps.MapCache`) shared across those calls.

Commands are named by *module path*: listing them never imports PyBullet, and a worker (a spawned
process, a Dask worker) imports the module itself from the path a task carries, so it never needs
the parent's view of the registry. Extra commands (plug-ins, tests) are added with
``$MARSBULLET_RUN_COMMANDS="name=package.module,other=package.other"``.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from marsbullet.core.config import StrictModel, validate
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import MAX_SEED, check_seed

__all__ = ["MAX_SEED", "RunCommand", "check_seed", "dumps", "get_command", "run_module"]

REGISTRY: dict[str, str] = {
    "explore": "marsbullet.missions.exploration",
    "anomaly": "marsbullet.missions.anomaly",
    "drive": "marsbullet.missions.drive",
}

#: Extra run commands, ``name=package.module`` separated by commas, for plug-ins and tests
#: (the module must expose ``Params`` and ``run`` like any registered command).
EXTRA_COMMANDS_ENV = "MARSBULLET_RUN_COMMANDS"


def command_table() -> dict[str, str]:
    """Name -> module path of every run command: the registry plus ``$MARSBULLET_RUN_COMMANDS``."""
    table = dict(REGISTRY)
    extra = os.environ.get(EXTRA_COMMANDS_ENV, "").strip()
    for item in filter(None, (part.strip() for part in extra.split(","))):
        name, sep, module = item.partition("=")
        if not sep or not name.strip() or not module.strip():
            raise InputError(EXTRA_COMMANDS_ENV, f"expected name=package.module, got {item!r}")
        table[name.strip()] = module.strip()
    return table


def load_module(path: str, name: str | None = None) -> ModuleType:
    """Import run-command module ``path`` and check it defines ``Params`` and ``run``."""
    try:
        module = importlib.import_module(path)
    except ModuleNotFoundError as exc:
        if exc.name and path.startswith(exc.name):
            label = f"run command {name!r}" if name else path
            raise InputError("command", f"{label} is not built yet ({path})") from None
        raise
    if not hasattr(module, "Params") or not callable(getattr(module, "run", None)):
        raise InputError("command", f"{path} does not define Params and run(params, seed)")
    return module


@dataclass(frozen=True)
class RunCommand:
    """A resolved run command: its name, module path and module."""

    name: str
    path: str
    module: ModuleType

    @property
    def model(self) -> type[StrictModel]:
        return self.module.Params

    def params(self, data: dict[str, Any]) -> StrictModel:
        """Validate a parameter dict (unknown keys and bad values raise InputError)."""
        return validate(self.model, data)

    def run(self, data: dict[str, Any], seed: int) -> dict[str, Any]:
        return self.module.run(self.params(data), check_seed(seed))

    def check(self, params: StrictModel, maps: Any = None) -> None:
        """The run's own input checks without simulating (nothing if the command has none)."""
        fn = getattr(self.module, "check", None)
        if callable(fn):
            fn(params, maps)

    def summary(self, record: dict[str, Any]) -> str:
        """The command's human summary of ``record`` (its JSON if it has no ``summary``)."""
        fn = getattr(self.module, "summary", None)
        return fn(record) if callable(fn) else dumps(record)


def get_command(name: str) -> RunCommand:
    """Resolve run command ``name`` (InputError naming ``command`` if unknown or not built)."""
    table = command_table()
    if not isinstance(name, str) or name not in table:
        known = ", ".join(sorted(table))
        raise InputError("command", f"unknown run command {name!r}; known: {known}")
    return RunCommand(name, table[name], load_module(table[name], name))


def dumps(value: Any, **kwargs: Any) -> str:
    """Strict JSON text of ``value``: NaN and Infinity are errors, not JavaScript literals."""
    kwargs.setdefault("sort_keys", True)
    kwargs.setdefault("separators", (",", ":"))
    return json.dumps(value, allow_nan=False, **kwargs)


def run_module(
    path: str, params: dict[str, Any], seed: int, hooks: Sequence[Any] = ()
) -> dict[str, Any]:
    """Run the command at module ``path`` (the worker entry point: no registry look-up).

    ``hooks`` (episode observers, e.g. a trace writer) are passed only when given: a plug-in
    command's ``run`` need not take them. The record comes back as plain, strict JSON types
    (tuples -> lists, numpy floats -> float), so what a store holds is exactly what a reader of
    the JSON gets back; a record holding NaN, Infinity or a non-JSON value is an error of the
    command.
    """
    module = load_module(path)
    args = (validate(module.Params, params), check_seed(seed))
    record = module.run(*args, hooks=list(hooks)) if hooks else module.run(*args)
    if not isinstance(record, dict):
        raise TypeError(f"run() of {path} returned {type(record).__name__}, not a dict")
    try:
        return json.loads(dumps(record, sort_keys=False))  # keep the command's key order
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"run() of {path} returned a record that is not strict JSON: {exc}"
        ) from None


def run_by_name(name: str, params: dict[str, Any], seed: int) -> dict[str, Any]:
    """Run command ``name`` with ``params`` and ``seed`` (picklable entry point for workers)."""
    return run_module(get_command(name).path, params, seed)
