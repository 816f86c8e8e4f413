"""Registry of run commands: the one entry point sweeps, the CLI and tests share.

A run command is a module exposing

* ``Params`` — a :class:`marsbullet.core.config.StrictModel` of its inputs (seed excluded), and
* ``run(params: Params, seed: int) -> dict`` — one complete run, returning a JSON-able record
  (deterministic for a given seed; no wall-clock fields in grid-body output).

Modules are named by import path so that listing commands never imports PyBullet.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from marsbullet.core.config import validate
from marsbullet.core.errors import InputError

REGISTRY: dict[str, str] = {
    "explore": "marsbullet.missions.exploration",
    "anomaly": "marsbullet.missions.anomaly",
    "drive": "marsbullet.missions.drive",
}


@dataclass(frozen=True)
class RunCommand:
    name: str
    module: ModuleType

    def params(self, data: dict[str, Any]):
        """Validate a parameter dict (unknown keys and bad values raise InputError)."""
        return validate(self.module.Params, data)

    def run(self, data: dict[str, Any], seed: int) -> dict[str, Any]:
        return self.module.run(self.params(data), seed)


def get_command(name: str) -> RunCommand:
    if name not in REGISTRY:
        raise InputError("command", f"unknown run command {name!r}; known: {', '.join(REGISTRY)}")
    return RunCommand(name, importlib.import_module(REGISTRY[name]))


def run_by_name(name: str, params: dict[str, Any], seed: int) -> dict[str, Any]:
    """Run command ``name`` with ``params`` and ``seed`` (picklable entry point for workers)."""
    return get_command(name).run(params, seed)
