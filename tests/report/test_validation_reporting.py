"""The validation study's reporting side on a staged folder: every run of the plan listed with
its status, per-part run tables, lost rovers of exploration and terrain runs, the rover
targets, F4 on both radios and the reviewer's summary, all generated from the folder.

The stores are synthetic (records with the fields the report reads, written through the
sweep store), so the numbers the blocks must show are known."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from marsbullet.studies import validation
from marsbullet.studies.validation import design, sweep_texts
from marsbullet.sweep import ResultStore, parse_sweep
from marsbullet.sweep.execute import Outcome

STAGE = 3  # seeds of the synthetic stage, of the plan's 20
TIP = {"robot": 1, "cause": "tipped", "manoeuvre": "recovering", "hazard": 4, "time": 90.0,
       "cell": [9, 31], "fault": "", "tilt_deg": [5.0, 20.0, 41.0]}  # fmt: skip
STRAND = {**TIP, "robot": 2, "cause": "stranded", "manoeuvre": "driving", "hazard": 3,
          "cell": [40, 12], "tilt_deg": [3.0]}  # fmt: skip
# F4's relative effect per arm, (base - rendezvous) / base, before the seed's noise
UNIQUE = {
    ("grid", None, "rendezvous"): 80.0,  # +0.20
    ("physics", False, "rendezvous"): 90.0,  # range only: +0.10
    ("physics", True, "rendezvous"): 150.0,  # line of sight: -0.50
    ("physics", "data", "rendezvous"): 95.0,  # data link only: +0.05
}


def _record(sweep: str, params: dict, seed: int) -> dict:
    body = params.get("body", "physics")
    physics = body == "physics"
    rec: dict = {"command": "explore", "seed": seed, "params": params}
    if sweep == "anomaly":
        error = [3.0 - 0.1 * seed - (0.5 if params["share"] else 0.0)] * 5
        rec.update(distance_error=error, final_distance_error=error[-1], final_strength_error=1.0)
        rec.update(strength_error=[1.0] * 5, team_distance_error=error)
        if physics:
            rec.update(tipped=0, fell_through_terrain=0, failed_moves={"blocked": 2}, sim_time=9.0)
        return rec
    radios = params.get("radio_line_of_sight") if physics else None
    unique = (
        UNIQUE.get((body, radios, params["strategy"]), 100.0) + seed * 0.5
        if params["strategy"] == "rendezvous"
        else 100.0 - seed * 0.5
    )
    n = params["robots"]
    rec.update(
        termination="completed",
        completed=True,
        steps=1000 - 100 * n + (300 if params["strategy"] == "base" else 0),
        movement_per_cell=0.8 - 0.05 * n,
        path_per_cell=0.9 - 0.05 * n,
        mean_unique_data=[unique] * 4,
        series={"max_unique_data": [unique * 2]},
        record_every=10,
        unreachable_cells=0,
        moves=100,
        path_length_cells=110.0,
        requests=4,
        exchanges=3,
        aborted_meetings=0,
    )
    if physics:
        lost = []
        if (radios, params["strategy"], n, seed) == (True, "base", 3, 1):
            lost = [TIP]
        if (radios, params["strategy"], n, seed) == (False, "rendezvous", 5, 0):
            lost = [STRAND]
        rec.update(
            tipped=sum(x["cause"] == "tipped" for x in lost),
            fell_through_terrain=0,
            lost_rovers=lost,
            stranded_robots=[x["robot"] for x in lost if x["cause"] == "stranded"],
            sim_time=500.0,
            cell_crossings=120,
            unreachable={"keep_out": 7},
            timing={"wall_s": 20.0, "peak_rss_mb": 300.0},
        )
    return rec


def _write_stage(out: Path) -> None:
    """A stage of the plan's design: its first STAGE seeds in the stores, one terrain run (range
    only, base, 3 rovers, seed 2) timed out."""
    from dataclasses import replace

    d = replace(design(False, out), explore_seeds=STAGE, anomaly_seeds=STAGE, terrain_seeds=STAGE)
    for name, text in sweep_texts(d).items():
        store = ResultStore(out / "stores" / validation.STORE.get(name, name))
        store.create()
        for t in parse_sweep(text, f"validation/{name}").tasks:
            p = t.params
            timeout = name == "terrain" and (
                p["radio_line_of_sight"],
                p["strategy"],
                p["robots"],
                t.seed,
            ) == (False, "base", 3, 2)
            rec = None if timeout else _record(name, p, t.seed)
            status = "timeout" if timeout else "ok"
            store.write(t, Outcome(t.key, status, rec, "timed out" if timeout else None, 1, 1, "w"))


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference20")
    _write_stage(out)
    mp = pytest.MonkeyPatch()
    real = validation.run_sweeps
    # the runs are in the stores already: the pass runs nothing, as a resumed pass would
    mp.setattr(validation, "run_sweeps", lambda d, o, *a, run=True, **k: real(d, o, run=False))
    mp.setattr(validation, "figure_4_5", lambda *a, **k: None)
    try:
        validation.reproduce(out, seeds=STAGE)
    finally:
        mp.undo()
    return out


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_runs_csv_lists_every_run_of_the_plan_with_its_status(staged):
    runs = _csv(staged / "runs.csv")
    # the plan: exploration 2 bodies x 2 strategies x 5 robot counts, anomaly 2 x 2 x 2 x 2,
    # terrain 5 radio-strategy cases x 2 robot counts, each x 20 seeds
    assert len(runs) == (20 + 16 + 10) * 20
    status = {}
    for r in runs:
        status[r["status"]] = status.get(r["status"], 0) + 1
    assert status == {"ok": 46 * STAGE - 1, "timeout": 1, "not run": 46 * (20 - STAGE)}
    assert {int(r["seed"]) for r in runs if r["status"] != "not run"} == set(range(STAGE))
    # the analysis is of the stage: its verdicts count the stage's runs as the design
    verdicts = _csv(staged / "verdicts.csv")
    f1 = next(v for v in verdicts if v["finding"] == "F1" and v["component"] == "robots=3")
    assert (f1["n_seeds"], f1["runs_design"]) == (str(STAGE), str(4 * STAGE))


def test_per_part_tables_and_lost_rovers_of_exploration_and_terrain(staged):
    explore = _csv(staged / "exploration_runs.csv")
    terrain = _csv(staged / "terrain_runs.csv")
    anomaly = _csv(staged / "anomaly_runs.csv")
    assert (len(explore), len(terrain), len(anomaly)) == (400, 200, 320)
    tipped = [r for r in explore if r["lost"] == "1"]
    assert [(r["strategy"], r["robots"], r["seed"], r["tipped"]) for r in tipped] == [
        ("base", "3", "1", "1")
    ]
    assert tipped[0]["lost_causes"] == "tipped@9,31(L4, recovering)"
    assert {r["keep_out_cells"] for r in explore if r["body"] == "physics" and r["status"] == "ok"}
    assert {r["status"] for r in terrain if r["seed"] == "2" and r["radios"] == "range only"} == {
        "ok",
        "timeout",
    }
    assert {r["failed_moves"] for r in anomaly if r["body"] == "physics" and r["status"] == "ok"}
    assert {r["failed_moves"] for r in anomaly if r["status"] == "ok"} == {"", "2"}
    lost = _csv(staged / "lost_rovers.csv")
    # the line-of-sight base run is in both sweeps (one run key): listed once, as exploration
    assert [(r["sweep"], r["radios"], r["cause"], r["seed"]) for r in lost] == [
        ("exploration", "line of sight", "tipped", "1"),
        ("terrain", "range only", "stranded", "0"),
    ]


def test_rover_targets_count_every_distinct_physics_rover_run(staged):
    from marsbullet.report.validation import targets_markdown

    md = targets_markdown(staged)
    # exploration physics: 2 strategies x (1+...+5) rovers x 3 seeds = 90 rovers in 30 runs;
    # terrain range only (base, rendezvous) and data link (rendezvous) at 3 and 5: 24 rovers
    # in 6 runs a seed, less the timed-out run's 3 rovers; the stage's 162 in 48, the plan's
    # 600 + 480 in 200 + 120
    assert "**159** in 47 runs (exploration 90 in 30, terrain range-only and data-link 69 " in md
    assert "in 17) of the design's 162 in 48 (the whole plan's: 1,080 in 320); 1 run failed" in md
    assert "| rovers tipped | 0 (≤ 1, its cause explained) | **1**: 1 recovering on level 4 |" in md
    assert "| rovers stranded | counted, with causes | **1**: 1 driving on level 3 |" in md
    assert "| rovers fallen through the terrain | 0 | **0** |" in md


def _table(md: str) -> dict[tuple[str, str], list[str]]:
    """(robots, arm) -> the row's cells, of a Markdown table's rows."""
    rows = {}
    for line in md.splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if len(cells) > 2 and cells[0].isdigit():
            rows[(cells[0], cells[1])] = cells
    return rows


def test_f4_on_both_radios_split_by_lost_rovers(staged):
    from marsbullet.report.validation import f4_markdown, radio_markdown

    rows = _table(f4_markdown(staged))
    # line of sight, 3 rovers: -0.50 +- the seeds' noise; the tipped rover (base, seed 1) puts
    # one of the three pairs in the "a rover lost" column, the other two in "no rover lost"
    los3 = rows[("3", "physics, line of sight")]
    assert los3[2].startswith("-0.51 [") and los3[2].endswith("(3)")
    assert los3[3].endswith("(2)") and los3[4] == "-0.51 (1)" and los3[5] == "1 of 3"
    assert rows[("5", "physics, line of sight")][4:] == ["– (0)", "0 of 3"]
    # the range-only base run with 3 rovers timed out at seed 2: two complete pairs
    assert rows[("3", "physics, range only")][2].endswith("(2)")
    assert rows[("5", "physics, range only")][5] == "1 of 3"  # the stranded rover, seed 0
    data = rows[("3", "physics, line of sight, data link only (base: line of sight)")]
    assert data[2].startswith("+0.04")
    assert rows[("3", "grid, range only")][3:] == ["–", "–", "–"]
    cells = _table(radio_markdown(staged))
    (five,) = [c for k, c in cells.items() if k[0] == "5"]
    # grid +0.20, physics range only +0.10, line of sight -0.50, data link only +0.05 (seed
    # 0, less the seeds' noise); the rovers' part -0.10, the radio's -0.60, the request link's
    # -0.55, each paired by seed
    assert five[1].startswith("+0.19") and five[2].startswith("+0.09")
    assert five[5].startswith("-0.10") and five[6].startswith("-0.60")
    assert five[7].startswith("-0.55")


def test_the_reviewers_summary_says_the_stage_and_what_decides_each_verdict(staged):
    from marsbullet.report.validation import paper_markdown

    md = paper_markdown(staged)
    assert md.startswith("**A stage of the design: seeds 0–2 of the plan's 20** on every sweep")
    # distinct runs: the terrain part's 4 line-of-sight rows a seed are exploration runs
    assert "the plan's runs: 125 ok, 1 timeout, 714 not run yet (of 840)." in md
    lines = {line.split("**")[1]: line for line in md.splitlines() if line.startswith("* **")}
    f3 = lines["F3"]
    assert "rendezvous finishes sooner: **holds**" in f3
    assert "Relative effect, grid → physics by robots: 1: +0.25 [" in f3
    assert "Decided by: holds (1, 2, 3, 4, 5): direction (p < 0.001) and non-inferiority" in f3
    # F4: the grid's +0.19 against the line-of-sight physics runs' -0.51
    assert "2: +0.19 [+0.17, +0.21] → -0.51 [" in lines["F4"]
    assert "**reverses**" in lines["F4"] and "direction against the paper" in lines["F4"]
    assert "range only → line of sight" in lines["T3"]
    assert "inconclusive (3)" in lines["T3"]  # two complete seeds at 3 rovers


def test_the_blocks_of_a_page_are_written_and_checked_and_a_folder_without_outputs_says_so(
    staged, tmp_path
):
    from marsbullet.report.validation import (
        DOCS_PARTS,
        docs_blocks,
        docs_drift,
        docs_marker,
        write_docs,
    )

    page = tmp_path / "page.md"
    page.write_text(
        "".join(
            f"{docs_marker(staged.name, p)}\nold\n{docs_marker(staged.name, p, end=True)}\n\n"
            for p in DOCS_PARTS
        )
    )
    assert set(docs_drift(staged, page)) == set(DOCS_PARTS)
    assert write_docs(staged, page) == list(DOCS_PARTS)
    assert docs_drift(staged, page) == []
    staged_blocks = docs_blocks(staged)
    # a stage says so in every block
    stage = "*A stage of the design: seeds 0–2 of the plan's 20; every figure below is of"
    assert all(staged_blocks[p].startswith(stage) for p in ("findings", "targets", "f4", "radio"))
    assert "seeds 0–2 of the plan's 20" in staged_blocks["paper"].split("\n")[0]
    rovers = staged_blocks["rovers"]
    assert "#### Lost rovers (exploration and terrain runs)" in rovers
    assert (
        "| terrain | range only | rendezvous | 5 | 0 | 2 | stranded | driving | 40,12 | 3 |"
        in rovers
    )
    blocks = docs_blocks(tmp_path / "nothing_yet")
    assert set(blocks) == set(DOCS_PARTS)
    said = "No outputs in `experiments/validation/nothing_yet/` yet"
    assert all(said in b for b in blocks.values())


def test_a_report_only_pass_on_the_staged_folder_writes_the_same_tables(staged, tmp_path):
    import shutil

    copy = tmp_path / staged.name
    shutil.copytree(staged, copy)
    mp = pytest.MonkeyPatch()
    mp.setattr(validation, "figure_4_5", lambda *a, **k: None)
    try:
        validation.reproduce(copy, report_only=True)
    finally:
        mp.undo()
    for name in ("runs.csv", "verdicts.csv", "terrain_runs.csv", "lost_rovers.csv"):
        assert (copy / name).read_text() == (staged / name).read_text(), name
    summary = json.loads((copy / "summary.json").read_text())
    assert summary["claims"]["F4"] == "rendezvous keeps less unique data at risk"


def test_a_pass_under_way_shows_in_runs_csv_but_not_in_the_stages_figures(staged, tmp_path):
    """A report-only pass while pass N+1 runs: its finished runs are listed in runs.csv, the
    stage's figures stay those of the N seeds; with no summary yet (the first pass still
    running) the stage is the seeds the stores have begun."""
    import shutil
    from dataclasses import replace

    from marsbullet.report.validation import targets_markdown

    copy = tmp_path / "under_way"
    shutil.copytree(staged, copy)
    d = replace(design(False, copy), explore_seeds=STAGE + 1)
    (task,) = [
        t
        for t in parse_sweep(sweep_texts(d)["exploration"], "validation/exploration").tasks
        if t.seed == STAGE and t.params["body"] == "physics" and t.params["robots"] == 3
        and t.params["strategy"] == "base"
    ]  # fmt: skip
    rec = _record("exploration", task.params, task.seed)
    rec.update(tipped=1, lost_rovers=[TIP])
    ResultStore(copy / "stores" / "exploration").write(
        task, Outcome(task.key, "ok", rec, None, 1, 1, "w")
    )
    before = targets_markdown(copy)
    mp = pytest.MonkeyPatch()
    mp.setattr(validation, "figure_4_5", lambda *a, **k: None)
    try:
        validation.reproduce(copy, report_only=True)
        runs = _csv(copy / "runs.csv")
        # the run is in both sweeps (the terrain part's line-of-sight base run): two rows
        assert sum(r["status"] == "ok" for r in runs) == 46 * STAGE - 1 + 2
        assert targets_markdown(copy) == before  # still the stage's 3 seeds: 1 tipped
        assert "**1**: 1 recovering on level 4" in before
        (copy / "summary.json").unlink()  # as if the first pass had not ended
        validation.reproduce(copy, report_only=True)
    finally:
        mp.undo()
    summary = json.loads((copy / "summary.json").read_text())
    assert summary["design"]["explore_seeds"] == STAGE + 1
    assert summary["plan_seeds"]["explore"] == 20
    assert "**2**: 2 recovering on level 4" in targets_markdown(copy)


def test_one_report_only_pass_rewrites_several_pages_and_checks_each_first(staged, tmp_path, capfd):
    import shutil

    from marsbullet.cli.main import main
    from marsbullet.report.validation import docs_marker

    folder = tmp_path / "reference20"
    shutil.copytree(staged, folder)
    for store in ("exploration", "anomaly"):  # what a sweep's start leaves in its store
        ResultStore(folder / "stores" / store).append_manifest({"event": "start"})
    (folder / ".marsbullet-study").write_text('{"study": "validation"}\n')

    def page(name: str, part: str) -> Path:
        path = tmp_path / name
        begin, end = docs_marker(folder.name, part), docs_marker(folder.name, part, end=True)
        path.write_text(f"# {name}\n\n{begin}\nold\n{end}\n")
        return path

    validation_page, radio_page = page("validation.md", "paper"), page("radio.md", "radio")
    other = tmp_path / "other.md"
    other.write_text("# no block of this folder\n")
    argv = ["reproduce", "validation", "--out", str(folder), "--report-only"]
    # a page without the folder's block is refused before any work, the first page untouched
    assert main([*argv, "--docs", str(validation_page), "--docs", str(other)]) == 2
    assert "--docs" in capfd.readouterr().err and "\nold\n" in validation_page.read_text()
    assert main([*argv, "--docs", str(validation_page), "--docs", str(radio_page)]) == 0
    out = capfd.readouterr().out
    assert f"rewrote {validation_page}: paper" in out and f"rewrote {radio_page}: radio" in out
    assert "A stage of the design: seeds 0–2 of the plan's 20" in validation_page.read_text()
    assert "the request link's ray" in radio_page.read_text()
