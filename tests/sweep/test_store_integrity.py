"""Stores keyed on content, commit records cross-checked with their Parquet rows, seeds bounded
before any run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sweep_helpers import fake_command_fixture, write  # noqa: F401

from marsbullet.core.errors import InputError
from marsbullet.sweep import ResultStore, load_summary, load_sweep, run_sweep
from marsbullet.sweep.spec import canonical_json, run_key
from marsbullet.sweep.store import _sha256

MAP_SWEEP = """
command = "explore"
seeds = 2
[fixed]
map = "{map}"
robots = 2
"""


def _map(path, wall_at: int) -> None:
    hazard = np.ones((12, 12), np.uint8)
    hazard[wall_at, :4] = 5
    np.save(path, hazard)


def test_a_map_file_is_keyed_by_its_content_and_a_changed_file_is_rerun(tmp_path):
    _map(tmp_path / "site.npy", 1)
    sweep_file = write(tmp_path, MAP_SWEEP.format(map="site.npy"))
    out = tmp_path / "store"
    import os

    cwd = os.getcwd()
    os.chdir(tmp_path)  # a relative map path, as a user types it
    try:
        first = run_sweep(load_sweep(sweep_file), out, workers=0, progress=False)
        assert first.statuses == {"ok": 2}
        again = run_sweep(load_sweep(sweep_file), out, workers=0, progress=False)
        assert again.skipped == 2 and again.ran == 0  # same content: nothing to do
        _map(tmp_path / "site.npy", 8)  # the same name, another map
        changed = load_sweep(sweep_file)
        result = run_sweep(changed, out, workers=0, progress=False)
    finally:
        os.chdir(cwd)
    assert result.skipped == 0 and result.statuses == {"ok": 2}  # re-run, not "done"
    store = ResultStore(out)
    assert len(store.keys()) == 4  # the older runs stay on disk ...
    commit = store.read_commit(changed.tasks[0].key)
    digest = commit["content"]["map"]
    assert digest == _sha256((tmp_path / "site.npy").read_bytes())
    summary = load_summary(out)  # ... but one content per configuration in every summary
    assert len(summary) == 2 and set(summary["content.map"]) == {digest}
    assert summary.attrs["superseded"] == 2
    csv = (out / "summary.csv").read_text().splitlines()
    assert len(csv) == 3 and all(digest in line for line in csv[1:])


def test_a_map_changed_after_the_sweep_started_fails_its_run_not_the_store(tmp_path):
    from marsbullet.sweep.execute import execute_task

    _map(tmp_path / "m.npy", 1)
    sweep = load_sweep(write(tmp_path, MAP_SWEEP.format(map=tmp_path / "m.npy")))
    _map(tmp_path / "m.npy", 9)
    outcome = execute_task(sweep.tasks[0])
    assert outcome.status == "error" and "changed since the sweep started" in outcome.error


def test_keys_of_runs_naming_no_file_are_unchanged():
    # the key derivation of canonical and generated maps is what committed stores hold
    params = {"map": "random"}
    body = {"v": 1, "command": "explore", "params": params, "seed": 3}
    import hashlib

    old = hashlib.sha256(canonical_json(body).encode()).hexdigest()[:32]
    assert run_key("explore", params, 3) == old
    assert run_key("explore", params, 3, {"map": "ab"}) != old


def test_minus_zero_and_zero_are_one_run(tmp_path):
    text = 'command = "anomaly"\n[grid]\nmoving = [0.0, -0.0]\n'
    with pytest.raises(InputError, match="twice"):
        load_sweep(write(tmp_path, text))


@pytest.mark.parametrize(
    "seeds", ["[9223372036854775808]", "{start = 9223372036854775807, count = 2}"]
)
def test_seeds_above_2_63_are_refused_before_any_run(tmp_path, seeds):
    sweep_file = write(tmp_path, f'command = "explore"\nseeds = {seeds}\n')
    with pytest.raises(InputError, match="seeds"):
        load_sweep(sweep_file)


def test_the_largest_seed_commits_and_the_summary_still_writes(tmp_path, fake_command):
    text = 'command = "fake"\nseeds = [9223372036854775807]\n[fixed]\nn = 3\n'
    result = run_sweep(load_sweep(write(tmp_path, text)), tmp_path / "s", workers=0, progress=False)
    assert result.statuses == {"ok": 1}
    assert load_summary(tmp_path / "s")["seed"].tolist() == [2**63 - 1]


def test_an_edited_commit_with_a_recomputed_checksum_is_redone(tmp_path, fake_command):
    text = 'command = "fake"\nseeds = 2\n[fixed]\nn = 3\n'
    sweep = load_sweep(write(tmp_path, text))
    out = tmp_path / "s"
    run_sweep(sweep, out, workers=0, progress=False)
    store = ResultStore(out)
    key = sweep.tasks[0].key
    path = store.json_path(key)
    commit = json.loads(path.read_text())
    honest = commit["record"]["mean"]
    commit["record"]["mean"] = honest + 1000.0  # a hand edit ...
    commit.pop("sha256")
    commit["sha256"] = _sha256(canonical_json(commit).encode())  # ... made to look intact
    path.write_text(canonical_json(commit) + "\n")
    state = store.state(key)
    assert state.state == "corrupt" and "disagree on 'mean'" in state.reason
    assert key not in set(load_summary(out)["key"])  # never averaged
    again = run_sweep(sweep, out, workers=0, progress=False)
    assert again.redone == {"corrupt": 1} and again.statuses == {"ok": 1}
    assert store.read_commit(key)["record"]["mean"] == honest
