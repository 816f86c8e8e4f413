"""The committed hazard cost table (assets/terrain/hazard_costs.json, ``marsbullet calibrate``)
against the formula, the current physics defaults, and a short re-measurement."""

import dataclasses
import json

import pytest

from marsbullet.bodies.physics.config import ADAPTIVE_LEVERS, PhysicsConfig
from marsbullet.bodies.physics.traversability import (
    BAND,
    CELL_SIZE,
    FAILURE_TICKS,
    crossing_terms,
    hazard_costs,
    load_table,
    table_path,
)
from marsbullet.terrain.heightfield import HeightfieldConfig


def test_the_table_is_packaged_and_complete():
    table = json.loads(table_path().read_text())
    assert table_path().parent.name == "terrain"  # shipped with the maps (asset_path)
    for key in ("command", "date", "wall_time_s", "cpu_time_s", "lanes", "seeds", "physics"):
        assert key in table, key
    assert set(table["levels"]) == {"1", "2", "3", "4", "5"}
    for level, row in table["levels"].items():
        assert row["trials"] == table["lanes"] == sum(r["lanes"] for r in row["runs"]), level
        assert row["crossed"] == round(row["success_rate"] * row["trials"])
    assert table["levels"]["5"]["crossed"] == 0
    assert all(table["levels"][k]["success_rate"] == 1.0 for k in ("1", "2", "3"))


def test_the_table_was_measured_on_the_current_defaults():
    # a change of the default physics or terrain makes the table stale: re-run calibrate
    # (the trials run at fidelity "full", where the adaptive levers change nothing)
    table = load_table()
    physics = dataclasses.asdict(PhysicsConfig())
    ignored = ("gui", "renderer", *ADAPTIVE_LEVERS)
    assert {k: v for k, v in table["physics"].items() if k not in ADAPTIVE_LEVERS} == {
        k: v for k, v in physics.items() if k not in ignored
    }
    hf = dataclasses.asdict(HeightfieldConfig())
    assert table["heightfield"] == {
        k: (list(v) if isinstance(v, tuple) else v) for k, v in hf.items() if k != "relief"
    }
    assert table["band_cells"] == BAND and table["band_m"] == BAND * HeightfieldConfig().cell_size


def test_costs_are_the_expected_crossing_time_from_the_table():
    levels = load_table()["levels"]
    cells = load_table()["band_m"] / CELL_SIZE
    v1 = levels[1]["mean_speed"]
    for level, (t, r) in zip((1, 2, 3, 4), crossing_terms(), strict=True):
        p = levels[level]["success_rate"] ** (1 / cells)
        assert t == pytest.approx(v1 / levels[level]["mean_speed"])
        assert r == pytest.approx((1 - p) / p * FAILURE_TICKS)
    assert hazard_costs() == tuple(round(t + r, 2) for t, r in crossing_terms())
    assert hazard_costs()[:3] == (1.0, 1.0, 1.0) and 1.05 < hazard_costs()[3] < 1.3


def test_a_table_from_elsewhere_is_read_and_a_broken_one_refused(tmp_path):
    table = json.loads(table_path().read_text())
    table["levels"]["4"]["success_rate"] = 1.0
    table["levels"]["4"]["mean_speed"] = table["levels"]["1"]["mean_speed"] / 2
    path = tmp_path / "t.json"
    path.write_text(json.dumps(table))
    assert hazard_costs(path)[3] == 2.0
    for broken in ({**table, "levels": {"1": table["levels"]["1"]}}, {"levels": []}, [1]):
        path.write_text(json.dumps(broken))
        with pytest.raises(ValueError, match="cost table"):
            hazard_costs(path)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="cost table"):
        hazard_costs(path)
    with pytest.raises(ValueError, match="cost table"):
        hazard_costs(tmp_path / "missing.json")


def test_the_table_agrees_with_a_short_re_measurement():  # ~9 s: 2 worlds of 4 lanes
    from marsbullet.bodies.physics.trials import hazard_trials

    levels = load_table()["levels"]
    for level in (1, 4):
        fresh = hazard_trials(level, lanes=4, band=BAND, seed=0, heightfield=HeightfieldConfig())
        # level 4's mean is over the few lanes that arrive (4 here, 16 in the table): looser
        rel = 0.03 if level == 1 else 0.08
        assert fresh["mean_speed"] == pytest.approx(levels[level]["mean_speed"], rel=rel)
        if level == 1:
            assert fresh["success_rate"] == 1.0
        else:  # 4 lanes: at least half cross, and not all fail where the table says most cross
            assert 0.5 <= fresh["success_rate"] and levels[4]["success_rate"] >= 0.5


def test_the_calibrate_command_writes_the_table(tmp_path, capsys):  # ~4 s: 5 worlds, 1 lane
    from marsbullet.cli.main import main

    out = tmp_path / "costs.json"
    status = main(["calibrate", "--lanes", "1", "--out", str(out)])
    cap = capsys.readouterr()
    assert sum(line.startswith("level ") for line in cap.err.splitlines()) == 5
    assert "lanes a level: 1, " in cap.out and cap.out.count("\n") == 7
    level_4 = next(line for line in cap.out.splitlines() if line.startswith("    4"))
    if " 0/1 " in level_4:  # one lane may well strand on level 4: a table that prices no level 4
        assert status == 3 and not out.exists()  # is shown, never written
        assert "level 4 was never crossed" in cap.err
        return
    assert status == 0
    table = json.loads(out.read_text())
    assert table["command"] == "marsbullet calibrate --lanes 1" and table["lanes"] == 1
    assert table["levels"]["1"]["crossed"] == 1 and table["levels"]["5"]["crossed"] == 0
    assert len(hazard_costs(out)) == 4


def test_the_docs_table_is_the_committed_table():
    from pathlib import Path

    from marsbullet.bodies.physics.traversability import DOCS_WHO, docs_block
    from marsbullet.core.docblocks import block

    docs = Path(__file__).resolve().parents[2] / "docs" / "physics.md"
    text = docs.read_text(encoding="utf-8")
    assert block(text, DOCS_WHO) == docs_block(load_table())


def test_write_docs_replaces_only_the_block(tmp_path):
    from marsbullet.bodies.physics.traversability import DOCS_WHO, write_docs
    from marsbullet.core.docblocks import markers

    DOCS_BEGIN, DOCS_END = markers(DOCS_WHO)
    page = tmp_path / "p.md"
    page.write_text(f"head\n{DOCS_BEGIN}\nold\n{DOCS_END}\ntail\n")
    write_docs(load_table(), page)
    text = page.read_text()
    assert text.startswith("head\n") and text.endswith("tail\n") and "old" not in text
    assert "| 4 |" in text


def test_the_docs_squeezed_cell_table_is_the_committed_experiment():
    import json

    from marsbullet.core.docblocks import block
    from tests.report.experiment_scripts import ROOT, load

    mod = load("experiments/physics/squeezed_cells.py")
    result = json.loads(mod.OUT.read_text())
    text = (ROOT / "docs" / "physics.md").read_text(encoding="utf-8")
    assert block(text, mod.DOCS_WHO) == mod.docs_table(result)
