"""Run keys of the committed sweeps are pinned: a new Params field, a changed default or a
renamed one would give every finished run a new key (and re-run it). The digests were taken
on the code that wrote those stores; a change that moves one is a change to every store."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from marsbullet.sweep import load_sweep, parse_sweep

ROOT = Path(__file__).resolve().parents[2]

#: sweep -> (runs, SHA-256 of its sorted task keys, one a line)
PINNED = {
    "validation/anomaly.toml": (
        320,
        "feda19f8e35c0a0c1a5b9a293de42ddfb4f242c96bd522e645df3a2d209e5df3",
    ),
    "validation/exploration.toml": (
        400,
        "3e7f4c9478cb59d7c19743f78ce0fea0be23d7ce44567f9db9e520360069fd0d",
    ),
    "validation/terrain.toml": (
        200,
        "01640ea3adbe02317de48c01fe311f487ae6b811f7f3ce48c9a2aba36fbc0157",
    ),
    "paper exploration study": (
        800,
        "a44c42a8900d0e325928ea505e7db090337f6dc6a74f3f647a0d37972f88401c",
    ),
    "radio study, grid": (
        720,
        "7803cdd0a6e92ed195bd68a31b421be235a5f216772efdb66fc342ceb3a75ead",
    ),
    # the passing-devil study's target runs (single passes, pairs, static devils)
    "devils study, targets": (
        240,
        "649bcc40cf5d3eb46fb211dd8348f159c0c8c24c8edbdfe7733cdeecff24a40c",
    ),
    "devils study, targets, quick": (
        36,
        "6ca9e3f6eef48c883e74add4e56bcee320af6b024a6fd71df2064f44df4c5d1d",
    ),
}


def _tasks(name: str, tmp_path: Path):
    if name.endswith(".toml"):
        return load_sweep(ROOT / "experiments" / name).tasks
    if name.startswith("devils study"):
        from marsbullet.studies.devils import specs
        from marsbullet.sweep.spec import make_tasks

        chosen = specs(name.endswith("quick"))
        return make_tasks([s for tag, s in chosen if tag["part"] != "campaign"])
    if name == "paper exploration study":
        from marsbullet.studies.exploration import study_sweep_text

        return parse_sweep(study_sweep_text(), name).tasks
    from marsbullet.studies import radio

    return radio._tasks(radio.design(False, tmp_path, ("grid",)))


def digest(keys: list[str]) -> str:
    return hashlib.sha256("\n".join(sorted(keys)).encode()).hexdigest()


@pytest.mark.parametrize("name", sorted(PINNED))
def test_task_keys_of_committed_sweeps_are_unchanged(name: str, tmp_path: Path) -> None:
    keys = [t.key for t in _tasks(name, tmp_path)]
    assert (len(keys), digest(keys)) == PINNED[name]


def test_the_digest_sees_one_key_change() -> None:
    keys = ["a" * 32, "b" * 32]
    assert digest(keys) != digest(["a" * 32, "c" * 32])
    assert digest(keys) == digest(list(reversed(keys)))
