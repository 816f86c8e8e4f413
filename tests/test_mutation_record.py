"""The committed mutation run (experiments/mutation/): every survivor has a reason, and the score
table counts equivalent mutants apart from killed ones (docs/testing.md)."""

from __future__ import annotations

from tests.report.experiment_scripts import load

record = load("experiments/mutation/record.py")

M = "marsbullet.core.paths.x_f__mutmut_{}"


def test_every_survivor_of_the_committed_run_has_a_reason_and_only_survivors_do():
    results = record.read_results()
    assert results and set(results.values()) <= {
        *record.KILLED,
        *record.SURVIVED,
        *record.NO_TESTS,
        "not checked",  # mutants the run did not reach (the table's "not run")
    }
    assert record.check_explained(results, record.read_explained()) == []


def test_the_table_counts_equivalent_survivors_as_not_killed():
    results = {M.format(1): "killed", M.format(2): "survived", M.format(3): "survived",
               M.format(4): "no tests", M.format(5): "timeout",
               M.format(6): "not checked"}  # fmt: skip
    explained = {"equivalent": {M.format(2): "same code"}, "open": {M.format(3): "untested"}}
    table = record.docs_block(results, explained).splitlines()
    assert table[2] == "| core.paths | 6 | 2 | 1 | 1 | 1 | 1 | 50.0 % | 66.7 % |"
    assert table[3] == "| **all** | 6 | 2 | 1 | 1 | 1 | 1 | 50.0 % | 66.7 % |"
    assert "* same code (1: `core.paths.f #2`)" in table
    assert "* untested (1: `core.paths.f #3`)" in table
    assert record.check_explained(results, {"equivalent": {}, "open": {}}) == [
        f"{M.format(2)}: survived, and has no reason in explained.toml",
        f"{M.format(3)}: survived, and has no reason in explained.toml",
    ]
    killed_but_listed = {"equivalent": {M.format(1): "x"}, "open": {}}
    assert f"{M.format(1)}: has a reason but is killed" in record.check_explained(
        results, killed_but_listed
    )


def test_method_mutants_are_counted_under_their_module():
    name = "marsbullet.core.seeding.xǁStreamsǁrng__mutmut_3"
    assert record.module_of(name) == "marsbullet.core.seeding"
    assert record.short(name) == "core.seeding.Streams.rng #3"


def test_a_run_of_some_modules_merges_over_the_committed_results_module_by_module():
    other = "marsbullet.core.seeding.x_g__mutmut_{}"
    committed = {M.format(1): "killed", M.format(2): "survived", other.format(1): "survived"}
    new = {M.format(1): "survived", M.format(3): "killed"}  # core.paths run again
    assert record.merged(committed, new) == {
        M.format(1): "survived",
        M.format(3): "killed",  # paths: this run's mutants only (#2 is gone)
        other.format(1): "survived",  # seeding: not run, its committed result kept
    }


def test_a_run_is_recorded_for_the_modules_asked_for_only():
    results = {
        "marsbullet.brain.gridgraph.x_a__mutmut_1": "killed",
        "marsbullet.brain.planner.xǁPlannerǁb__mutmut_2": "survived",
        "marsbullet.brain.exploration.mission.x_c__mutmut_3": "killed",
        "marsbullet.brain.exploration.strategies.relay.x_d__mutmut_4": "killed",
        "marsbullet.brain.gridgraphs.x_e__mutmut_5": "killed",  # a longer name, not a submodule
    }
    got = record.only_modules(
        results, ["marsbullet.brain.gridgraph", "marsbullet.brain.exploration"]
    )
    assert sorted(got) == [
        "marsbullet.brain.exploration.mission.x_c__mutmut_3",
        "marsbullet.brain.exploration.strategies.relay.x_d__mutmut_4",
        "marsbullet.brain.gridgraph.x_a__mutmut_1",
    ]
    assert record.only_modules(results, None) == results
