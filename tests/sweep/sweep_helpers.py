"""Shared pieces of the sweep tests (not a conftest: test folders here have no packages)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from marsbullet.sweep.spec import EXTRA_COMMANDS_ENV
from marsbullet.sweep.store import ResultStore

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
#: Columns that depend on the machine and the moment, not on the run.
VOLATILE = ("elapsed_s", "cpu_s", "worker")


@pytest.fixture(name="fake_command")
def fake_command_fixture(monkeypatch: pytest.MonkeyPatch) -> str:
    """Register the test-only ``fake`` run command (for this process and any child it starts)."""
    monkeypatch.setenv(EXTRA_COMMANDS_ENV, "fake=fake_commands")
    path = os.pathsep.join(filter(None, [str(HERE), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("PYTHONPATH", path)
    monkeypatch.syspath_prepend(str(HERE))
    return "fake"


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def records(out: Path) -> dict[str, dict]:
    """key -> (status, record) of every committed run: what must not depend on the backend."""
    return {
        c["key"]: {"status": c["status"], "record": c["record"], "seed": c["seed"]}
        for c in ResultStore(out).commits()
    }


def run_tables(out: Path):
    """The per-run Parquet rows of a store, minus volatile columns, sorted by key."""
    from marsbullet.sweep import load_runs

    frame = load_runs(out).drop(columns=list(VOLATILE))
    return frame.sort_values("key").reset_index(drop=True)


def canonical(frame) -> str:
    """A comparable text form of a frame (object cells hold numpy arrays)."""
    rows = frame.to_dict(orient="records")

    def plain(v):
        if hasattr(v, "tolist"):
            return plain(v.tolist())
        if isinstance(v, list):
            return [plain(x) for x in v]
        if isinstance(v, float) and v != v:
            return "NaN"
        return v

    return json.dumps([{k: plain(v) for k, v in r.items()} for r in rows], sort_keys=True)
