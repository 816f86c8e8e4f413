"""Load a script of ``experiments/`` as a module (they are scripts, not a package), for the
tests that check a page's generated block against what the script writes."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]


def load(relative: str) -> ModuleType:
    """The script at ``ROOT / relative`` (e.g. ``experiments/radio/attribution.py``)."""
    path = ROOT / relative
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
