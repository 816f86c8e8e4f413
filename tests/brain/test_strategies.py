"""Communication strategies: the registry, a strategy written from docs/strategies.md alone
(the page's own example, imported from outside the package), and the conformance kit - the
built-ins pass it, and strategies that break each rule fail it."""

from __future__ import annotations

import importlib
import json
import re
import sys
from collections import deque
from pathlib import Path

import pytest

from marsbullet.brain.events import BASE
from marsbullet.brain.exploration import strategies
from marsbullet.brain.exploration.state import Mode
from marsbullet.brain.exploration.strategies import Strategy, register_strategy
from marsbullet.core.errors import InputError
from marsbullet.missions import exploration
from marsbullet.missions.conformance import ConformanceError, check_strategy

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "strategies.md"


def _example_source() -> str:
    text = PAGE.read_text(encoding="utf-8")
    block = re.search(
        r"<!-- strategy example begin -->\n```python\n(.*?)```\n<!-- strategy example end -->",
        text,
        re.S,
    )
    assert block, "docs/strategies.md lost its example block"
    return block.group(1)


@pytest.fixture
def near_base(tmp_path, monkeypatch):
    """The page's example as a user's module (outside the package), imported."""
    (tmp_path / "user_near_base.py").write_text(_example_source(), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    strategies.unregister_strategy("near_base")
    module = importlib.import_module("user_near_base")
    yield module
    strategies.unregister_strategy("near_base")
    sys.modules.pop("user_near_base", None)


# ---------------------------------------------------------------------- built-ins
@pytest.mark.parametrize("name", ["base", "rendezvous", "none"])
def test_the_built_in_strategies_pass_the_kit_on_the_grid(name):
    records = check_strategy(name)
    exchanges = sum(r["exchanges"] for r in records)
    assert (exchanges == 0) == (name == "none")


def test_link_meetings_pass_the_kit():
    check_strategy("rendezvous", robots=(3,), radio="uhf", meeting="link")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["base", "rendezvous"])
def test_the_built_in_strategies_pass_the_kit_on_physics(name):
    check_strategy(name, bodies=("physics",), robots=(2,), seeds=(0,))


# ---------------------------------------------------------------------- the docs' example
def test_the_example_of_the_docs_registers_and_runs_on_the_grid(near_base):
    assert "near_base" in strategies.strategy_names()
    records = check_strategy("near_base", {"radius": 6.0}, robots=(3,))
    assert all(r["params"]["strategy_options"] == {"radius": 6.0} for r in records)
    assert sum(r["exchanges"] for r in records) > 0
    # the option matters: with a radius of 0 only robots at the base itself deliver
    far = exploration.run(exploration.Params(**_small("near_base", {"radius": 30.0})), 0)
    near = exploration.run(exploration.Params(**_small("near_base", {"radius": 1.0})), 0)
    assert far["exchanges"] > near["exchanges"]


@pytest.mark.slow
def test_the_example_of_the_docs_runs_on_physics(near_base):
    check_strategy("near_base", {"radius": 6.0}, bodies=("physics",), robots=(2,), seeds=(0,))


def test_the_example_on_physics_runs_a_short_run(near_base):
    # not the whole kit (that is the slow test): one short physics run, the strategy deciding
    params = _small("near_base", {"radius": 6.0}, body="physics", size=(12, 12), robots=2)
    record = exploration.run(exploration.Params(**params, max_steps=120), 0)
    assert record["params"]["strategy"] == "near_base" and record["steps"] > 0


def _small(name, options, **more):
    p = {"map": "random", "size": (24, 24), "connection_time": 40.0, "robots": 3}
    return {**p, "strategy": name, "strategy_options": options, **more}


def test_options_are_validated_like_every_parameter(near_base):
    with pytest.raises(ValueError, match="strategy_options"):
        exploration.Params(strategy="near_base", strategy_options={"radious": 3})
    with pytest.raises(ValueError, match="radius"):
        exploration.Params(strategy="near_base", strategy_options={"radius": "far"})
    with pytest.raises(ValueError, match="takes no options"):
        exploration.Params(strategy="base", strategy_options={"radius": 3})
    with pytest.raises(ValueError, match="unknown strategy 'nearbase'"):
        exploration.Params(strategy="nearbase")
    # every option spelt out in the dump (the run key names the full setting)
    dumped = exploration.Params(strategy="near_base").model_dump(mode="json")
    assert dumped["strategy_options"] == {"radius": 20.0}
    assert "strategy_options" not in exploration.Params(strategy="base").model_dump()


def test_the_cli_takes_a_strategy_and_its_options(near_base, capsys):
    from marsbullet.cli.main import main

    argv = ["explore", "--map", "random", "--size", "16x16", "--robots", "2", "--json"]
    assert main([*argv, "--strategy", "near_base", "--strategy-options", "radius=4"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["params"]["strategy_options"] == {"radius": 4.0}
    assert main([*argv, "--strategy", "near_base", "--strategy-options", "radius=-"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--strategy-options" in err[0]


def test_a_sweep_file_names_the_strategy_and_its_options(near_base):
    from marsbullet.sweep import parse_sweep

    text = (
        'name = "s"\ncommand = "explore"\nseeds = 1\n\n[fixed]\nstrategy = "near_base"\n'
        'map = "random"\nsize = [16, 16]\n\n[fixed.strategy_options]\nradius = 5\n'
    )
    (task,) = parse_sweep(text, "s").tasks
    assert task.params["strategy_options"] == {"radius": 5.0}
    with pytest.raises(InputError, match="strategy_options"):
        parse_sweep(text.replace("radius = 5", "radius = 5\nspeed = 1"), "s")


# ---------------------------------------------------------------------- the registry
def test_the_registry_refuses_built_in_names_and_duplicates(near_base):
    class Base(Strategy):
        name = "base"

    with pytest.raises(ValueError, match="built in"):
        register_strategy(Base)
    clash = type("Clash", (Strategy,), {"name": "near_base"})
    with pytest.raises(ValueError, match="registered already"):
        register_strategy(clash)
    with pytest.raises(TypeError, match="is not a Strategy subclass"):
        register_strategy(object)  # type: ignore[arg-type]
    for bad in (5, "two words"):
        odd = type("Odd", (Strategy,), {"name": bad})
        with pytest.raises(ValueError, match=f"must be an identifier, got {bad!r}"):
            register_strategy(odd)
    assert strategies.strategy_names()[:3] == ["base", "rendezvous", "none"]


def test_an_entry_point_adds_a_strategy(tmp_path, monkeypatch):
    (tmp_path / "ep_strategy.py").write_text(
        "from marsbullet.brain.exploration.strategies import Strategy\n\n"
        "class Quiet(Strategy):\n    name = 'quiet'\n\n"
        "class NotStrategy:\n    name = 'notstrat'\n",
        encoding="utf-8",
    )
    info = tmp_path / "ep_strategy-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ep-strategy\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        # a built-in name, a class that is no Strategy, and one under another name than its
        # own are passed over; the others still load
        "[marsbullet.strategies]\nbase = ep_strategy:Quiet\nnotstrat = ep_strategy:NotStrategy\n"
        "misnamed = ep_strategy:Quiet\nquiet = ep_strategy:Quiet\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(strategies, "_loaded_entry_points", False)
    try:
        assert strategies.get_strategy("quiet").__name__ == "Quiet"
        assert strategies.get_strategy("base") is strategies.BaseStation
        names = strategies.strategy_names()
        assert "quiet" in names and "notstrat" not in names and "misnamed" not in names
        record = exploration.run(exploration.Params(**_small("quiet", {})), 0)
        assert record["exchanges"] == 0 and record["params"]["strategy"] == "quiet"
        # the entry points are read once per process: one unregistered stays away
        strategies.unregister_strategy("quiet")
        with pytest.raises(KeyError, match="unknown strategy 'quiet'"):
            strategies.get_strategy("quiet")
    finally:
        strategies.unregister_strategy("quiet")
        sys.modules.pop("ep_strategy", None)


# ---------------------------------------------------------------------- the kit can fail
class _Teleport(Strategy):
    """Exchanges with the base from anywhere: no link needed (wrong)."""

    name = "teleport"

    def threshold(self, r, tick, links):
        if not links.short_link(r.rid, BASE):
            self.brain.transfers.exchange(r, None)


class _Forgets(Strategy):
    """Wipes what a robot holds when its threshold is reached (wrong)."""

    name = "forgets"

    def threshold(self, r, tick, links):
        led = self.brain.ledger
        led.holders &= ~led.bit(r.rid)
        r.new_data = 0


class _Stood(Strategy):
    """Agrees a meeting and never resolves it (wrong)."""

    name = "stood_up"
    meetings = True

    def threshold(self, r, tick, links):
        others = [p for p in self.brain.robots if p.rid != r.rid and p.mode is Mode.EXPLORE]
        if others:
            here, there = links.position(r.rid), links.position(others[0].rid)
            self.brain.meetings.agree(r, others[0], (here, there), ([here], [there]), tick + 5)

    def goal(self, r):
        return r.meeting_cell


class _Moody(Strategy):
    """Decides by a random number that no seed controls (wrong)."""

    name = "moody"

    def threshold(self, r, tick, links):
        import random

        if random.random() < 0.5:
            here = links.position(r.rid)
            route = self.brain.planner.route(here, self.brain.start, self.brain.safe(r, here))
            if route:
                r.mode, r.path = Mode.TO_BASE, deque(route[1:])

    def travel(self, r, tick, links):
        if links.short_link(r.rid, BASE):
            self.brain.transfers.contact(r, None, links)
        elif not r.path:
            r.mode = Mode.EXPLORE

    def goal(self, r):
        return self.brain.start


@pytest.mark.parametrize(
    "cls, rule",
    [
        (_Teleport, "exchange without a link"),
        (_Forgets, "data conservation"),
        (_Stood, "meeting not resolved"),
        (_Moody, "not deterministic"),
    ],
)
def test_the_kit_fails_a_strategy_that_breaks_a_rule(cls, rule):
    register_strategy(cls, replace=True)
    try:
        with pytest.raises(ConformanceError, match=rule):
            check_strategy(cls.name, robots=(3,), seeds=(0,))
    finally:
        strategies.unregister_strategy(cls.name)
