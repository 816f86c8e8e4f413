"""A non-editable install: no command writes inside the installed package.

The package is installed into a fresh folder (``pip install --no-deps --target``), every command
is run from an empty working folder against that copy, and the package's files (names, sizes,
content) must be what they were. Slow (a wheel build): ``pytest -m slow``.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow

COMMANDS = [
    "explore --map random --size 12x12 --trace t.npz --video v.mp4",
    "anomaly --steps 5",
    "render t.npz --out r.mp4 --size 160x120",
    "calibrate --lanes 1",  # its default --out: a user folder, never the packaged table
    "sweep ok.toml --out store --workers 0 --keep-traces",
    "report store --html",
    "reproduce validation --report-only --out nothing",  # refused: nothing there to report
]


def _files(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and "__pycache__" not in p.parts
    }


def test_no_command_writes_inside_the_installed_package(tmp_path):
    target = tmp_path / "site"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--target",
         str(target), str(ROOT)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert build.returncode == 0, build.stderr
    package = target / "marsbullet"
    assert (package / "assets" / "terrain" / "hazard_costs.json").is_file()  # in the wheel
    before = _files(package)
    work = tmp_path / "work"
    work.mkdir()
    (work / "ok.toml").write_text('command = "explore"\n[fixed]\nmap = "random"\nsize = [12, 12]\n')
    env = {**os.environ, "PYTHONPATH": str(target), "PYTHONDONTWRITEBYTECODE": "1"}
    where = subprocess.run(
        [sys.executable, "-c", "import marsbullet; print(marsbullet.__file__)"],
        cwd=work, env=env, capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert where.startswith(str(package)), where  # the installed copy, not a checkout
    for command in COMMANDS:
        done = subprocess.run(
            [sys.executable, "-m", "marsbullet.cli.main", *command.split()],
            cwd=work, env=env, capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert "Traceback" not in done.stderr, (command, done.stderr)
        assert done.returncode in (0, 2, 3), (command, done.stderr)
        assert _files(package) == before, command
