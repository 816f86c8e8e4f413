"""The ``radio`` run parameter: validation, the CLI, and grid runs with each preset."""

from __future__ import annotations

import json

import pytest

from marsbullet.bodies.grid.exploration import GridExplorationBody
from marsbullet.brain.exploration.body import BASE
from marsbullet.cli.main import main
from marsbullet.core.config import validate
from marsbullet.core.errors import InputError
from marsbullet.missions.exploration import Params, prepare, run

SMALL = {"map": "random", "size": (24, 24), "robots": 2}


def _exit(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.mark.parametrize(
    "data, field",
    [
        ({"radio": "lora"}, "radio"),
        ({"radio": "uhf", "radio_power": -1.0}, "radio_power"),
        ({"radio": "uhf", "radio_power": 0.0}, "radio_power"),
        ({"radio_power": 1.0}, "radio_power"),  # paper: no link budget to give a power
        ({"radio": "ray", "radio_power": 1.0}, "radio_power"),
        ({"radio": "uhf", "radio_line_of_sight": False}, "radio_line_of_sight"),
        ({"radio": "ray", "radio_line_of_sight": False}, "radio_line_of_sight"),
        ({"exchange": "timed"}, "exchange"),  # the paper's links have no throughput
        ({"radio": "ray", "exchange": "timed"}, "exchange"),
        ({"radio": "uhf", "exchange": "timed", "data_unit": 0}, "data_unit"),
    ],
)
def test_bad_radio_settings_name_the_field(data, field):
    with pytest.raises(InputError) as exc:
        validate(Params, data)
    assert exc.value.field == field


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--radio", "lora"], "--radio"),
        (["--radio", "wifi", "--radio-power", "-0.5"], "--radio-power"),
        (["--radio", "uhf", "--no-radio-line-of-sight"], "--radio-line-of-sight"),
    ],
)
def test_the_cli_exits_2_naming_the_flag(argv, flag, capfd):
    assert _exit(["explore", "--map", "random", "--size", "16x16", *argv]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0]


def test_paper_records_keep_their_params_and_other_radios_say_theirs(capfd):
    # the paper's radio leaves no trace in the record, so its JSON stays byte-identical
    assert "radio" not in run(Params(**SMALL), 0)["params"]
    assert main(["explore", "--map", "random", "--size", "16x16", "--radio", "wifi", "--json"]) == 0
    params = json.loads(capfd.readouterr().out)["params"]
    assert params["radio"] == "wifi" and "radio_power" not in params
    rec = run(Params(**SMALL, radio="uhf", radio_power=2.0), 0)
    assert rec["params"]["radio"] == "uhf" and rec["params"]["radio_power"] == 2.0


def test_a_budget_radio_with_links_everywhere_is_the_paper():
    # 48 m of site, a 5 W UHF radio: every link in range is up, so the run is the paper's
    assert run(Params(**SMALL, radio="uhf"), 3) == {
        **run(Params(**SMALL), 3),
        "params": Params(**SMALL, radio="uhf").model_dump(mode="json"),
    }


def test_grid_runs_are_deterministic_and_the_radio_matters():
    # 0.1 uW of Wi-Fi: requests across the site fail, so fewer meetings are agreed
    weak = Params(**SMALL, radio="wifi", radio_power=1e-7)
    a, b = run(weak, 5), run(weak, 5)
    assert a == b
    paper = run(Params(**SMALL), 5)
    assert a["exchanges"] < paper["exchanges"]


@pytest.mark.parametrize("sight, short, long_", [(True, True, True), ("data", True, False)])
def test_radio_line_of_sight_chooses_the_links_the_model_decides(sight, short, long_):
    prepared = prepare(Params(**SMALL, radio="ray", radio_line_of_sight=sight), 0)
    with prepared:
        body = prepared.episode.body
        assert isinstance(body, GridExplorationBody)
        assert (body._short_model is not None, body._long_model is not None) == (short, long_)
        asked = []
        model = body.links

        def up(radio, ea, eb):
            asked.append(radio)
            return False

        model.up = up
        model.ups(0).clear(), model.ups(1).clear()
        body.cells = [body.base_cell, body.base_cell + 1]
        assert body.short_link(0, 1) is not short
        assert body.long_link(0, BASE) is not long_
        assert asked == [r for r, on in ((0, short), (1, long_)) if on]


def test_a_radio_checks_that_the_heights_fit_before_a_grid_run():
    from marsbullet.missions.exploration import check

    # the physics body drives on its heights: they must fit as they are
    big = Params(map="random", size=(1000, 1000), radio="uhf", body="physics")
    with pytest.raises(InputError) as exc:
        check(big)
    assert exc.value.field == "cell_size"
    check(Params(map="random", size=(1000, 1000)))  # the paper's radio needs no heights
    # the grid's radio samples a map more coarsely where the physics heights do not fit
    check(Params(map="random", size=(1000, 1000), radio="uhf"))
