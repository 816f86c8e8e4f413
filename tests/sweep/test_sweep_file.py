import pytest
from sweep_helpers import fake_command_fixture  # noqa: F401

from marsbullet.core.errors import InputError
from marsbullet.missions import exploration
from marsbullet.sweep import load_sweep, parse_sweep, run_key

EXPLORE = """
name = "tiny"
command = "explore"
seeds = 3
[fixed]
map = "random"
size = [16, 16]
[grid]
strategy = ["base", "rendezvous"]
robots = [1, 2]
"""


def test_grid_times_seeds_and_swept_names():
    sweep = parse_sweep(EXPLORE)
    assert len(sweep.tasks) == 2 * 2 * 3
    assert sweep.swept == ("strategy", "robots")
    assert sweep.seeds == (0, 1, 2)
    assert len({t.key for t in sweep.tasks}) == len(sweep.tasks)
    first = sweep.tasks[0]
    # Canonical params carry every default, so the key does not depend on spelling.
    default = exploration.Params().connection_time
    assert first.params["connection_time"] == default and first.params["size"] == [16, 16]
    assert first.module == "marsbullet.missions.exploration"


def test_key_ignores_spelling_of_defaults_but_not_values_or_seed():
    a = parse_sweep(EXPLORE).tasks[0]
    default = exploration.Params().connection_time
    spelt = f'map = "random"\nconnection_time = {int(default)}'
    b = parse_sweep(EXPLORE.replace('map = "random"', spelt))
    assert b.tasks[0].key == a.key
    c = parse_sweep(EXPLORE.replace('map = "random"', f"{spelt}1"))
    assert c.tasks[0].key != a.key
    assert run_key("explore", a.params, 1) != run_key("explore", a.params, 0)
    assert run_key("explore", a.params, 0) == a.key


def test_cases_and_seed_forms(fake_command):
    text = """
command = "fake"
seeds = {start = 10, count = 2}
[grid]
x = [1.0, 2.0]
[[cases]]
n = 4
[[cases]]
n = 6
mode = "raise"
"""
    sweep = parse_sweep(text)
    assert len(sweep.tasks) == 2 * 2 * 2
    assert {t.seed for t in sweep.tasks} == {10, 11}
    assert [t.params["n"] for t in sweep.tasks[:4]] == [4] * 4
    assert set(sweep.swept) == {"n", "mode", "x"}
    assert parse_sweep('command = "fake"\nseeds = [3, 7]').seeds == (3, 7)


def test_a_case_with_its_own_seeds_runs_at_those_seeds_only(fake_command):
    text = """
command = "fake"
seeds = 2
[[cases]]
n = 4
[[cases]]
n = 6
seeds = [7]
[[cases]]
n = 8
seeds = {start = 3, count = 2}
"""
    sweep = parse_sweep(text)
    assert [(t.params["n"], t.seed) for t in sweep.tasks] == [
        (4, 0), (4, 1), (6, 7), (8, 3), (8, 4),
    ]  # fmt: skip
    assert sweep.seeds == (0, 1, 7, 3, 4)  # every seed run, in run order
    assert "seeds" not in sweep.tasks[2].params
    with pytest.raises(InputError) as info:  # the same run twice, by its seeds
        parse_sweep('command = "fake"\nseeds = 2\n[[cases]]\nn = 4\n[[cases]]\nn = 4\nseeds = [1]')
    assert info.value.field == "cases"


def test_a_list_of_runs_spelt_as_cases_keeps_every_run_key():
    from marsbullet.sweep import RunSpec
    from marsbullet.sweep.spec import make_tasks
    from marsbullet.sweep.sweepfile import cases_text, toml_value

    devil = {"x": 100 / 3, "y": 50 + 1e-9, "vx": -4.5, "vy": 1e-7, "t_start": 0.0}
    runs = [  # floats that a short spelling would round, nested tables, per-run seeds
        RunSpec("anomaly", {"devil_list": [devil], "field": "physical", "steps": 20}, 4),
        RunSpec("anomaly", {"devil_list": [devil, {**devil, "x": 9.0}], "steps": 20}, 0),
    ]
    sweep = parse_sweep(cases_text("runs", runs, timeout=60))
    assert [t.key for t in sweep.tasks] == [t.key for t in make_tasks(runs)]
    assert [t.seed for t in sweep.tasks] == [4, 0] and sweep.timeout == 60.0
    assert toml_value({"a b": 'say "hi"', "k": [True, float("inf")]}) == (
        '{"a b" = "say \\"hi\\"", k = [true, inf]}'
    )
    with pytest.raises(ValueError, match="TOML"):
        toml_value(None)


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ('command = "explore"\n[[cases]]\nseeds = [1, 1]', "cases[0].seeds"),
        ('command = "explore"\nsedes = 3', "sedes"),
        ('command = "explore"\n[grid]\nrobtos = [1, 2]', "grid.robtos"),
        ('command = "explore"\n[fixed]\nrobots = 0', "fixed.robots"),
        ('command = "explore"\n[grid]\nrobots = [2, "x"]', "grid.robots"),
        ('command = "explore"\n[grid]\nrobots = 3', "grid.robots"),
        ('command = "explore"\n[grid]\nrobots = []', "grid.robots"),
        ('command = "explore"\n[[cases]]\nstrategy = "teleport"', "cases[0].strategy"),
        ('command = "explore"\n[fixed]\nrobots = 2\n[grid]\nrobots = [1]', "grid.robots"),
        ('command = "explore"\nseeds = 0', "seeds"),
        ('command = "explore"\nseeds = [1, 1]', "seeds"),
        ('command = "explore"\nseeds = {start = 0, cout = 3}', "seeds.cout"),
        ('command = "explore"\ntimeout = -1', "timeout"),
        ('command = "teleport"', "command"),
        ("seeds = 3", "command"),
        ('command = "explore"\nseeds = 3\n[fixed]\nmap = "rugged"\n[grid]\nx = [', "<sweep>"),
    ],
)
def test_bad_sweep_files_name_the_field(text, field):
    with pytest.raises(InputError) as info:
        parse_sweep(text)
    assert info.value.field == field


def test_missing_file(tmp_path):
    with pytest.raises(InputError) as info:
        load_sweep(tmp_path / "nope.toml")
    assert "not found" in str(info.value)


def test_shipped_sweep_files_are_valid():
    from sweep_helpers import REPO

    files = sorted((REPO / "experiments" / "sweeps").glob("*.toml"))
    assert {f.stem for f in files} >= {"smoke", "exploration", "anomaly"}
    sizes = {f.stem: len(load_sweep(f).tasks) for f in files}
    assert sizes["exploration"] == 2 * 2 * 5 * 2 * 20
    assert sizes["anomaly"] == 2 * 2 * 20
    # The paper sweep is the study `marsbullet reproduce` runs: the very same run keys.
    from marsbullet.studies.exploration import study_specs
    from marsbullet.sweep.spec import make_tasks

    paper = load_sweep(REPO / "experiments" / "sweeps" / "exploration.toml")
    assert {t.key for t in paper.tasks} == {t.key for t in make_tasks(study_specs())}
