"""The run commands' CLI: flags generated from Params, strict JSON, bad input exits 2."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path
from typing import Any

import pytest

from marsbullet.cli.main import RUN_SUBCOMMANDS, build_parser, main
from marsbullet.cli.runcommand import flag_of
from marsbullet.runs import get_command

ROOT = Path(__file__).resolve().parents[2]


def _reject_constant(name: str) -> Any:
    raise ValueError(f"non-standard JSON constant {name}")


def strict_loads(text: str) -> Any:
    """``json.loads`` that refuses NaN, Infinity and -Infinity."""
    return json.loads(text, parse_constant=_reject_constant)


def _exit(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own errors (e.g. an int flag given "abc")
        return int(exc.code or 0)


def _options(name: str) -> set[str]:
    parser = build_parser(full=True)
    sub = next(a for a in parser._actions if a.dest == "command").choices[name]
    return {opt for action in sub._actions for opt in action.option_strings}


@pytest.mark.parametrize("name", RUN_SUBCOMMANDS)
def test_every_params_field_is_a_flag(name):
    options = _options(name)
    for field, info in get_command(name).model.model_fields.items():
        assert flag_of(field) in options, field
        if info.annotation is bool:
            assert "--no-" + flag_of(field)[2:] in options, field
    assert {"--seed", "--json"} <= options


@pytest.mark.parametrize(
    "argv",
    [
        ["explore", "--map", "random", "--size", "16x16", "--robots", "2", "--seed", "1"],
        ["anomaly", "--steps", "4", "--robots", "2", "--seed", "2"],
        ["drive", "--start", "10,10", "--waypoints", "11,10", "--timeout", "15", "--seed", "0"],
    ],
    ids=lambda argv: argv[0],
)
def test_every_command_prints_strict_json_and_a_summary(argv, capfd):
    assert main([*argv, "--json"]) == 0
    out = capfd.readouterr().out
    assert out.count("\n") == 1
    record = strict_loads(out)
    assert record["command"] == argv[0] and record["seed"] == int(argv[-1])
    params = get_command(argv[0]).params(record["params"])  # every input, JSON types
    assert params.model_dump(mode="json") == record["params"]
    assert main(argv) == 0
    summary = capfd.readouterr().out
    assert summary.strip() and not summary.startswith("{")


def test_long_range_default_is_none_and_unlimited(capfd):
    base = ["explore", "--map", "random", "--size", "16x16", "--robots", "2", "--json"]
    assert main(base) == 0
    default = strict_loads(capfd.readouterr().out)
    assert default["params"]["long_range"] is None
    assert main([*base, "--long-range", "1e6"]) == 0
    far = strict_loads(capfd.readouterr().out)
    for key in ("steps", "moves", "movement_per_cell", "exchanges"):
        assert default[key] == far[key]


def test_list_and_nested_syntaxes_agree_with_json(capfd):
    argv = ["anomaly", "--steps", "2", "--json"]
    assert main([*argv, "--devil-list", "x=20,y=70;x=80,y=30,strength=9e3"]) == 0
    kv = strict_loads(capfd.readouterr().out)
    js = '[{"x": 20, "y": 70}, {"x": 80, "y": 30, "strength": 9000}]'
    assert main([*argv, "--devil-list", js]) == 0
    assert strict_loads(capfd.readouterr().out) == kv
    assert main([*argv, "--devil-at", "20", "70", "--devil-at", "80", "30"]) == 0
    at = strict_loads(capfd.readouterr().out)
    assert [d["x"] for d in at["devils"]] == [20.0, 80.0]
    assert kv["devils"][1]["strength"] == 9000.0


@pytest.mark.parametrize("name", [None, *RUN_SUBCOMMANDS])
def test_help_reads(name, capsys):
    argv = ["--help"] if name is None else [name, "--help"]
    assert _exit(argv) == 0
    out = capsys.readouterr().out
    if name is None:
        assert all(cmd in out for cmd in RUN_SUBCOMMANDS)
    else:
        assert "value syntax" in out and "--seed" in out and "(default" in out


def test_top_level_help_names_every_reproduce_study(capsys):
    from marsbullet.cli.main import SUBCOMMANDS
    from marsbullet.cli.reproduce import STUDIES

    assert _exit(["--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps lines: words, not lines
    after = SUBCOMMANDS[SUBCOMMANDS.index("reproduce") + 1]
    entry = out[out.index(" reproduce ") : out.index(f" {after} ")]
    missing = [study for study in STUDIES if study not in entry]
    assert not missing, entry
    assert _exit(["reproduce", "--help"]) == 0
    usage = " ".join(capsys.readouterr().out.split())
    assert all(f"{study}:" in usage for study in STUDIES), usage


def _documented_command_lines() -> list[list[str]]:
    """Every ``marsbullet explore|anomaly|drive ...`` line of README.md and docs/*.md."""
    lines = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text(encoding="utf-8").replace("\\\n", " ")  # shell line continuations
        for line in text.splitlines():
            m = re.match(r"\s*marsbullet (explore|anomaly|drive)\b(.*)$", line)
            if m:
                argv = shlex.split(m.group(0).split("#")[0])[1:]
                lines.append(argv)
    return lines


@pytest.mark.parametrize("argv", _documented_command_lines(), ids=" ".join)
def test_documented_command_lines_parse(argv):
    build_parser(argv).parse_args(argv)  # raises (SystemExit or InputError) on a bad flag


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["explore", "--seed", "-1"], "--seed"),
        (["anomaly", "--seed", "-1"], "--seed"),
        (["drive", "--seed", "-1"], "--seed"),
        (["explore", "--robots", "abc"], "--robots"),
        (["explore", "--robots", "0"], "--robots"),
        (["explore", "--connection-time", "nan"], "--connection-time"),
        (["explore", "--long-range", "inf"], "--long-range"),
        (["explore", "--size", "48x48"], "--size"),  # only with --map random
        (["explore", "--map", "random", "--size", "2x2"], "--size"),
        (["explore", "--map", "random", "--size", "big"], "--size"),
        (["explore", "--hazard-costs", "1,2"], "--hazard-costs"),
        (["explore", "--hazard-costs", "1,0,1,1"], "--hazard-costs"),
        (["explore", "--cell-size", "nan"], "--cell-size"),
        (["explore", "--strategy", "relais"], "--strategy"),
        (["anomaly", "--strength", "nan"], "--strength"),
        (["anomaly", "--moving", "inf"], "--moving"),
        (["anomaly", "--lifetime", "0"], "--lifetime"),
        (["anomaly", "--devil-at", "-3", "40"], "--devil-at"),
        (["anomaly", "--devil-at", "nan", "40"], "--devil-at"),
        (["anomaly", "--devil-list", "x=1"], "--devil-list"),
        (["anomaly", "--devil-list", "[{"], "--devil-list"),
        (["anomaly", "--estimator", "kalman"], "--estimator"),
        (["anomaly", "--share", "--robots", "1.5"], "--robots"),
        (["drive", "--start", "3"], "--start"),
        (["drive", "--starts", "10,10;10,10"], "--starts"),
        (["drive", "--waypoints", "1,2;oops"], "--waypoints"),
        (["drive", "--devil", "x=1,colour=2"], "--devil"),
        (["drive", "--timeout", "nan"], "--timeout"),
        (["drive", "--cell-size", "0.01"], "--cell-size"),
        (["sweep", "experiments/sweeps/smoke.toml", "--out", "x", "--timeout", "nan"], "--timeout"),
    ],
)
def test_bad_input_exits_2_naming_the_option(argv, flag, capfd):
    assert _exit(argv) == 2
    err = capfd.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and flag in lines[0], err
    assert "--Params" not in err and "--vertex-spacing" not in err


@pytest.mark.parametrize(
    "argv, value",
    [
        ([], True),
        (["--radio-line-of-sight"], True),
        (["--radio-line-of-sight", "data"], "data"),
        (["--radio-line-of-sight", "false"], False),
        (["--no-radio-line-of-sight"], False),
    ],
)
def test_a_bool_that_may_be_a_word_takes_both_spellings(argv, value, capfd):
    # radio_line_of_sight is true, false or "data": --x, --x WORD and --no-x all work
    base = ["explore", "--map", "random", "--size", "16x16", "--robots", "2", "--json"]
    assert main([*base, *argv]) == 0
    assert strict_loads(capfd.readouterr().out)["params"]["radio_line_of_sight"] == value


def test_a_bool_that_may_be_a_word_names_its_words_on_bad_input(capfd):
    assert _exit(["explore", "--radio-line-of-sight", "bogus"]) == 2
    err = capfd.readouterr().err
    assert "--radio-line-of-sight" in err and "true, false, data" in err and "Traceback" not in err
