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


@pytest.mark.parametrize(
    ("text", "field"),
    [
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
