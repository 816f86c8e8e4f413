"""The passing-devils study: its design, its target table, its committed docs block."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from marsbullet.cli.main import main
from marsbullet.episode.devils import closest_approach
from marsbullet.fields.placement import DevilPlacement
from marsbullet.report.devils import docs_text, markdown_targets, target_rows
from marsbullet.studies import devils as study

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT / "experiments" / "anomaly" / "reference" / "devils"


def test_a_designed_pass_passes_where_and_when_it_says():
    p = study.passing(20.0, 15.0, -30.0, 320.0)
    devil = DevilPlacement(**p).to_devil(5000.0, 75.0)
    t = closest_approach(devil, study.CENTRE)
    assert t == pytest.approx(320.0)
    assert np.hypot(*(devil.position(t) - np.array(study.CENTRE))) == pytest.approx(30.0)
    assert np.hypot(*(devil.position(devil.t_start) - devil.position(t))) == pytest.approx(800.0)


def test_the_arms_are_paired_and_the_campaign_is_seeded():
    specs = study.specs(quick=True)
    singles = [(tag, s) for tag, s in specs if tag["part"] == "single" and tag["seed"] == 1]
    by_speed: dict[float, list] = {}
    for tag, s in singles:
        by_speed.setdefault(tag["speed"], []).append(s.params["devil_list"])
    for lists in by_speed.values():
        assert len(lists) == 4 and all(d == lists[0] for d in lists)  # 3 formations + chase
    a, wind = study.campaign_devils(3)
    assert (a, wind) == study.campaign_devils(3) and a != study.campaign_devils(4)[0]
    counts = [len(study.campaign_devils(s)[0]) for s in range(200)]
    assert 1.3 <= np.mean(counts) <= 3.4  # the Martian rate over the 1 km^2 site
    for d in a:
        assert 0 <= d["x"] <= study.SITE and 30 <= d["lifetime"] <= 1800
        assert 1.0 <= math.hypot(d["vx"], d["vy"]) <= 21.0


def _row(**kw):
    base = {"part": "single", "arm": "grid", "speed": 5.0, "seed": 0, "found": True,
            "track_error": 1.0, "speed_error": 0.01, "heading_error_deg": 1.0,
            "strength_error": 0.01, "charge_error": 0.02}  # fmt: skip
    return {**base, **kw}


def test_targets_count_a_lost_devil_as_lost():
    rows = [_row(seed=s) for s in range(3)]
    t = target_rows(rows)[0]
    assert t["met"] == "yes" and t["measured"] == 1.0
    rows = [_row(seed=s, found=False, track_error=None) for s in range(2)] + [_row(seed=2)]
    t = target_rows(rows)[0]
    assert t["met"] == "no" and t["shown"].startswith("lost") and "(1/3 found)" in t["shown"]
    pair = [
        _row(part="pair", seed=0, devil=0, track_error=2.0, tracks_found=3, false_detections=1),
        _row(part="pair", seed=0, devil=1, track_error=6.0, tracks_found=3, false_detections=1),
        _row(part="pair", seed=1, devil=0, track_error=1.0, tracks_found=2, false_detections=0),
        _row(part="pair", seed=1, devil=1, track_error=1.0, tracks_found=2, false_detections=0),
    ]
    (t,) = [t for t in target_rows(pair) if t["figure"].startswith("2 devils")]
    assert t["measured"] == 0.5 and t["shown"] == "50 %; 1/5 (20 %)" and t["met"] == "no"
    assert "| 2 devils" in markdown_targets([t])


def test_reproduce_devils_refuses_a_page_without_its_block(tmp_path, capfd):
    page = tmp_path / "page.md"
    page.write_text("no block\n")
    code = main(
        ["reproduce", "devils", "--quick", "--out", str(tmp_path / "o"), "--docs", str(page)]
    )
    assert code == 2 and "--docs" in capfd.readouterr().err


@pytest.mark.parametrize("folder, quick", [("devils_quick", True), ("devils", False)])
def test_the_committed_docs_blocks_match_the_committed_references(folder, quick):
    from marsbullet.core.docblocks import block

    ref = REFERENCE.parent / folder
    if not ref.is_dir() and not quick:
        pytest.skip("the full design's reference is not committed")
    page = (ROOT / "docs" / "anomaly.md").read_text()
    expected = (ref / "docs_block.md").read_text().strip("\n")
    assert block(page, study.docs_block(quick)) == expected
    # and the block is what the study's analysis of the committed rows writes
    rows = [_typed(r) for r in csv.DictReader((ref / "runs.csv").open())]
    summary = json.loads((ref / "summary.json").read_text())
    camp = [r for r in rows if r["part"] == "campaign"]
    assert docs_text(target_rows(rows), camp, summary, rows).strip("\n") == expected


def _typed(row: dict[str, str]) -> dict:
    out: dict = {}
    for k, v in row.items():
        if v == "":
            out[k] = None
        elif v in ("True", "False"):
            out[k] = v == "True"
        elif k in ("seed", "devil", "tracks_found", "false_detections"):
            out[k] = int(v)
        elif k in ("part", "arm"):
            out[k] = v
        else:
            out[k] = float(v)
    return out
