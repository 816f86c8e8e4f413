"""Backends agree, failures are recorded, damaged results are recomputed."""

from __future__ import annotations

import json

import pytest
from sweep_helpers import canonical, fake_command_fixture, records, run_tables, write  # noqa: F401

from marsbullet.core.errors import InputError
from marsbullet.missions import exploration
from marsbullet.sweep import ResultStore, load_summary, load_sweep, map_runs, run_sweep
from marsbullet.sweep.spec import RunSpec

TINY_EXPLORE = """
name = "tiny-explore"
command = "explore"
seeds = 2
[fixed]
map = "random"
size = [20, 20]
connection_time = 20.0
[grid]
strategy = ["base", "rendezvous"]
robots = [1, 2]
"""

FAILURES = """
name = "failures"
command = "fake"
seeds = 3
[[cases]]
x = 1.0
[[cases]]
x = 2.0
mode = "raise"
bad_seeds = [1]
[[cases]]
x = 3.0
mode = "hang"
bad_seeds = [2]
"""


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=40,
    )
    yield cluster
    cluster.close()


def test_one_worker_two_workers_and_dask_give_identical_results(tmp_path, dask_cluster):
    sweep = load_sweep(write(tmp_path, TINY_EXPLORE))
    outs = {
        "w1": run_sweep(sweep, tmp_path / "w1", workers=1, progress=False),
        "w2": run_sweep(sweep, tmp_path / "w2", workers=2, progress=False),
        "dask": run_sweep(
            sweep,
            tmp_path / "dask",
            backend="dask",
            scheduler=dask_cluster.scheduler_address,
            progress=False,
        ),
    }
    for res in outs.values():
        assert res.statuses == {"ok": 8} and res.skipped == 0
    base = records(tmp_path / "w1")
    assert len(base) == 8
    # Records equal the ones the command gives when called directly in this process.
    for task in sweep.tasks:
        direct = exploration.run(exploration.Params(**task.params), task.seed)
        assert base[task.key]["record"] == json.loads(json.dumps(direct))
    table = canonical(run_tables(tmp_path / "w1"))
    for name in ("w2", "dask"):
        assert records(tmp_path / name) == base
        assert canonical(run_tables(tmp_path / name)) == table
    # The manifest records what the Dask workers run, not only the client.
    (found,) = ResultStore(tmp_path / "dask").manifest()[0]["worker_versions"]
    assert found["workers"] == 2 and found["marsbullet"] not in ("", "not installed")
    workers = set(load_summary(tmp_path / "w2")["worker"])
    assert len(workers) >= 1 and all(":" in w for w in workers)


def test_raising_and_hanging_runs_are_recorded_and_the_sweep_goes_on(tmp_path, fake_command):
    sweep = load_sweep(write(tmp_path, FAILURES))
    res = run_sweep(sweep, tmp_path / "out", workers=2, timeout=1.0, progress=False)
    assert res.statuses == {"ok": 7, "error": 1, "timeout": 1}
    summary = load_summary(tmp_path / "out").set_index(["param.x", "seed"])
    assert summary.loc[(2.0, 1), "status"] == "error"
    assert "deliberate failure at seed 1" in summary.loc[(2.0, 1), "error"]
    assert summary.loc[(3.0, 2), "status"] == "timeout"
    assert summary.loc[(3.0, 2), "elapsed_s"] < 5
    ok = summary[summary.status == "ok"]
    assert len(ok) == 7 and ok["final"].notna().all()
    # A resumed sweep does not retry recorded failures unless asked to.
    again = run_sweep(sweep, tmp_path / "out", workers=2, timeout=1.0, progress=False)
    assert again.skipped == 9 and again.ran == 0
    retry = run_sweep(
        sweep, tmp_path / "out", workers=2, timeout=1.0, retry_failed=True, progress=False
    )
    assert retry.ran == 2 and retry.redone == {"failed": 2}


def test_failures_on_dask_are_recorded_too(tmp_path, fake_command, dask_cluster):
    sweep = load_sweep(write(tmp_path, FAILURES))
    res = run_sweep(
        sweep,
        tmp_path / "out",
        backend="dask",
        scheduler=dask_cluster.scheduler_address,
        timeout=1.0,
        progress=False,
    )
    assert res.statuses == {"ok": 7, "error": 1, "timeout": 1}
    # The worker that ran the hanging run is healthy afterwards.
    assert len(dask_cluster.scheduler_info["workers"]) == 2


def test_a_run_stuck_in_native_code_or_crashing_is_recorded(tmp_path, fake_command):
    text = """
command = "fake"
seeds = 4
[[cases]]
mode = "hang_hard"
bad_seeds = [1]
[[cases]]
mode = "crash"
bad_seeds = [2]
x = 2.0
"""
    sweep = load_sweep(write(tmp_path, text))
    res = run_sweep(sweep, tmp_path / "out", workers=2, timeout=1.0, progress=False)
    assert res.statuses == {"ok": 6, "timeout": 1, "crashed": 1}
    summary = load_summary(tmp_path / "out").set_index(["param.mode", "seed"])
    assert summary.loc[("hang_hard", 1), "status"] == "timeout"
    assert summary.loc[("crash", 2), "status"] == "crashed"


def test_corrupt_result_files_are_detected_and_recomputed(tmp_path, fake_command):
    sweep = load_sweep(write(tmp_path, 'command = "fake"\nseeds = 6'))
    out = tmp_path / "out"
    run_sweep(sweep, out, workers=0, progress=False)
    before = records(out)
    store = ResultStore(out)
    k_parquet, k_json, k_partial = (t.key for t in sweep.tasks[:3])
    data = bytearray(store.parquet_path(k_parquet).read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte inside the Parquet file
    store.parquet_path(k_parquet).write_bytes(bytes(data))
    text = store.json_path(k_json).read_text().replace('"seed":1', '"seed":7')
    store.json_path(k_json).write_text(text)
    store.json_path(k_partial).unlink()  # as if killed between the two writes
    assert store.state(k_parquet).state == "corrupt"
    assert store.state(k_json).state == "corrupt"
    assert store.state(k_partial).state == "partial"
    res = run_sweep(sweep, out, workers=0, progress=False)
    assert res.ran == 3 and res.skipped == 3
    assert res.redone == {"corrupt": 2, "partial": 1}
    assert records(out) == before
    assert all(store.state(t.key).state == "finished" for t in sweep.tasks)


def test_map_runs_keeps_its_contract(fake_command):
    specs = [RunSpec("fake", {"x": 0.5}, s) for s in range(4)]
    inline = map_runs(specs, workers=1, progress=False)
    pooled = map_runs(specs, workers=2, progress=False)
    assert inline == pooled and [r["nested"]["label"] for r in inline] == ["s0", "s1", "s2", "s3"]
    with pytest.raises(RuntimeError, match="deliberate failure"):
        map_runs([RunSpec("fake", {"mode": "raise"}, 0)], workers=2, progress=False)
    with pytest.raises(InputError):
        map_runs([RunSpec("fake", {"mood": "raise"}, 0)], workers=1, progress=False)


def test_out_must_be_a_store(tmp_path, fake_command):
    sweep = load_sweep(write(tmp_path, 'command = "fake"'))
    other = tmp_path / "photos"
    other.mkdir()
    (other / "cat.jpg").write_bytes(b"\xff")
    with pytest.raises(InputError) as info:
        run_sweep(sweep, other, workers=0, progress=False)
    assert info.value.field == "--out"
    with pytest.raises(InputError):
        run_sweep(sweep, tmp_path / "x", backend="slurm", progress=False)


def test_local_workers_are_recycled(tmp_path, fake_command):
    sweep = load_sweep(write(tmp_path, 'command = "fake"\nseeds = 6'))
    run_sweep(sweep, tmp_path / "out", workers=1, max_tasks_per_child=2, progress=False)
    summary = load_summary(tmp_path / "out")
    assert (summary["status"] == "ok").all()
    # One worker process at a time, a fresh one every two runs: memory cannot creep.
    assert summary.groupby("worker").size().tolist() == [2, 2, 2]


def test_a_parameter_of_mixed_types_is_stored_in_the_summary_as_text(tmp_path, fake_command):
    # radio_line_of_sight is true, false or "data": Parquet cannot hold bool and str in one
    # column, and the sweep used to end in a traceback after every run had finished
    text = 'command = "fake"\nseeds = 1\n\n[grid]\nflag = [true, false, "both"]\n'
    res = run_sweep(load_sweep(write(tmp_path, text)), tmp_path / "out", workers=1, progress=False)
    assert res.statuses == {"ok": 3}
    summary = load_summary(tmp_path / "out")
    assert sorted(summary["param.flag"]) == ["both", "false", "true"]
    assert (tmp_path / "out" / "summary.csv").read_text().count("both") >= 1
    from marsbullet.cli.main import main

    assert main(["report", str(tmp_path / "out"), "--no-figures"]) == 0  # groups by param.flag


def test_the_longest_runs_start_first():
    from marsbullet.sweep.runner import longest_first
    from marsbullet.sweep.spec import Task

    def task(key, **params):
        return Task(key, "explore", "marsbullet.missions.exploration", params, 0)

    tasks = [
        task("grid", body="grid", strategy="base", robots=1),
        task("rdv5", body="physics", strategy="rendezvous", robots=5),
        task("base1", body="physics", strategy="base", robots=1),
        task("rdv1", body="physics", strategy="rendezvous", robots=1),
        task("rdv1-again", body="physics", strategy="rendezvous", robots=1),
    ]
    order = [t.key for t in longest_first(tasks, "marsbullet.missions.exploration")]
    assert order == ["base1", "rdv5", "rdv1", "rdv1-again", "grid"]  # ties keep sweep order
    # a command without a cost estimate keeps the sweep's order
    assert longest_first(tasks, "marsbullet.missions.drive") == tasks


def test_a_list_of_runs_is_stored_resumed_and_read_back_in_order(tmp_path, fake_command):
    from marsbullet.sweep import RunsFailed, run_specs

    specs = [RunSpec("fake", {"x": x, "n": 5}, seed) for x, seed in ((1.0, 3), (2.0, 0), (1.0, 0))]
    first, result = run_specs(specs[:2], tmp_path / "s", "runs", workers=0, progress=False)
    assert result.skipped == 0 and [r["inputs"]["seed"] for r in first] == [3, 0]
    assert first == map_runs(specs[:2], progress=False)  # the records a plain map gives
    again, result = run_specs(specs, tmp_path / "s", "runs", workers=0, progress=False)
    assert result.skipped == 2 and again[:2] == first  # nothing run twice
    assert [(r["inputs"]["x"], r["seed"]) for r in again] == [(1.0, 3), (2.0, 0), (1.0, 0)]
    bad = [*specs, RunSpec("fake", {"mode": "raise"}, 1)]
    with pytest.raises(RunsFailed, match="1 of 4 runs did not finish ok"):
        run_specs(bad, tmp_path / "s", "runs", workers=0, progress=False)
    assert len(ResultStore(tmp_path / "s").keys()) == 4  # the failure is committed too
