"""The radio study's design and analysis (``reproduce radio``), on made-up run rows: the
study itself runs for minutes (docs/radio.md, "The F4 question")."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from marsbullet.studies import radio
from marsbullet.studies import validation_effects as effects


@pytest.fixture
def design(tmp_path) -> radio.RadioDesign:
    return replace(radio.design(True, tmp_path), seeds=20)


def test_the_design_runs_every_arm_once(design):
    tasks = radio._tasks(design)
    # 2 bodies x 3 radios x (base + rendezvous x 2 meetings) x 2 robot counts x 20 seeds
    assert len(tasks) == 2 * 3 * 3 * 2 * 20
    assert len({t.key for t in tasks}) == len(tasks)
    grid_paper = [t for t in tasks if t.params["body"] == "grid" and "radio" not in t.params]
    # the paper's radio is left out of the run keys; its line of sight is off on both bodies
    assert grid_paper and all(t.params["radio_line_of_sight"] is False for t in grid_paper)
    assert not any(
        t.params.get("meeting") == "link" and t.params["strategy"] == "base" for t in tasks
    )


def _rows(design, reverse: tuple[str, str, str]) -> list[dict]:
    """Every run completed; F4's effect in the paper's direction (base keeps ~2x the data
    at risk) except on arm ``reverse``, where rendezvous keeps twice the base's."""
    rng = np.random.default_rng(1)
    rows = []
    for t in radio._tasks(design):
        p = t.params
        arm = (p["body"], p.get("radio", "paper"), p.get("meeting", "paper"))
        base = p["strategy"] == "base"
        row = effects.run_row("exploration", p, t.seed, effects.OK, None, {})
        unique = 100.0 if base else (200.0 if arm == reverse else 50.0)
        row.update(
            sweep="radio",
            radio=arm[1],
            meeting=arm[2],
            termination="completed",
            completed=True,
            steps=(300.0 if base else 200.0) + rng.normal(0, 5),
            moves_per_cell=(1.5 if base else 1.2) / p["robots"] + rng.normal(0, 0.01),
            mean_unique=unique * (1 + rng.normal(0, 0.05)),
            requests="",
            exchanges="",
            aborted_meetings="",
        )
        rows.append(row)
    return rows


def test_an_arm_that_reverses_f4_reads_reverses_and_the_others_hold(design, tmp_path):
    rows = _rows(design, ("physics", "ray", "paper"))
    _, findings = radio.analyse(design, rows)
    verdict = {f["finding"]: f["verdict"] for f in findings}
    assert verdict["F4 [physics, ray]"] == "reverses"
    assert verdict["F4 [grid, ray]"] == "holds"
    assert verdict["F4 [physics, ray, link meetings]"] == "holds"
    assert verdict["F1 [physics, ray]"] == "holds"
    # every arm but the reference, for each of F1-F4
    assert len(findings) == 4 * (len(radio.arms()) - 1)
    files = radio.write_outputs(tmp_path, design, rows, wall=12.0)
    for name in files:
        assert (tmp_path / name).is_file() and (tmp_path / name).stat().st_size > 0
    with (tmp_path / "verdict_grid.csv").open() as fh:
        grid = {r["finding"]: r for r in csv.DictReader(fh)}
    assert grid["F4"]["physics, ray"] == "reverses"
    assert "| F4 |" in (tmp_path / "docs_block.md").read_text()


def test_the_full_design_on_the_grid_alone_writes_every_output(tmp_path):
    d = replace(radio.design(False, tmp_path, bodies=("grid",)), seeds=4)
    rows = _rows(d, ("grid", "ray", "paper"))
    assert {r["body"] for r in rows} == {"grid"} and {r["robots"] for r in rows} == {2, 3, 4, 5}
    _, findings = radio.analyse(d, rows)
    assert len(findings) == 4 * 5  # the grid's five arms besides the reference
    for name in radio.write_outputs(tmp_path, d, rows, wall=None):
        assert (tmp_path / name).stat().st_size > 0


def test_runs_that_stalled_are_left_out_and_named(design):
    rows = _rows(design, ("physics", "ray", "paper"))
    for r in rows:
        if (
            r["body"] == "physics"
            and r["radio"] == "uhf"
            and r["strategy"] == "base"
            and r["seed"] == 3
        ):
            r.update(completed=False, termination="stalled")
    comps, _ = radio.analyse(design, rows)
    c = next(c for c in comps if c.finding == "F4 [physics, uhf]" and c.component == "robots=2")
    assert (
        c.n == 19
        and "stalled" in c.left_out
        and "seeds 3" in c.left_out.replace("(seeds 3)", "seeds 3")
    )


def test_the_cli_names_a_page_without_the_block(tmp_path, capfd):
    from marsbullet.cli.main import main

    page = tmp_path / "page.md"
    page.write_text("no block here\n")
    try:
        code = main(
            ["reproduce", "radio", "--quick", "--out", str(tmp_path / "o"), "--docs", str(page)]
        )
    except SystemExit as exc:
        code = int(exc.code or 0)
    assert code == 2 and "--docs" in capfd.readouterr().err
    assert not (tmp_path / "o" / "stores").exists()  # nothing ran


@pytest.mark.parametrize(
    "folder, quick, bodies",
    [("reference_quick", True, ("grid", "physics")), ("reference_grid", False, ("grid",))],
)
def test_the_committed_docs_blocks_match_the_committed_references(folder, quick, bodies):
    from marsbullet.core.docblocks import block

    root = Path(__file__).resolve().parents[2]
    ref = root / "experiments" / "radio" / folder
    page = (root / "docs" / "studies" / "radio.md").read_text()
    expected = (ref / "docs_block.md").read_text().strip("\n")
    assert block(page, radio.docs_block(quick, bodies)) == expected
    # and the block is what the analysis of the committed runs writes
    d = radio.design(quick, ref, bodies)
    with (ref / "runs.csv").open() as fh:
        rows = [_from_csv(r) for r in csv.DictReader(fh)]
    summary = __import__("json").loads((ref / "summary.json").read_text())
    comps, findings = radio.analyse(d, rows)
    assert radio.docs_text(d, rows, comps, findings, summary).strip("\n") == expected


def _from_csv(r: dict[str, str]) -> dict:
    row = effects._from_csv(r)
    for k in ("requests", "exchanges", "aborted_meetings"):
        row[k] = r[k]
    row["wall_s"] = r["wall_s"]
    return row


def test_the_docs_attribution_table_is_the_committed_references():
    from marsbullet.core.docblocks import block
    from tests.report.experiment_scripts import ROOT, load

    mod = load("experiments/radio/attribution.py")
    page = (ROOT / "docs" / "studies" / "radio.md").read_text()
    assert block(page, mod.DOCS_WHO) == mod.table()


# ---------------------------------------------------------------------- the paper's scale
def test_the_f4_questions_run_keys_are_the_committed_ones(tmp_path):
    """Adding the scale part changes no run of the F4 question (its full design's keys, as
    the committed reference's runs were made)."""
    import hashlib

    pinned = {
        ("grid",): "7803cdd0a6e92ed195bd68a31b421be235a5f216772efdb66fc342ceb3a75ead",
        ("grid", "physics"): "ad3ef3cc996b2934ea23bddd206ee2276e91d236232d4e2555c43b6ee685301c",
    }
    for bodies, digest in pinned.items():
        keys = sorted(t.key for t in radio._tasks(radio.design(False, tmp_path, bodies)))
        assert hashlib.sha256("\n".join(keys).encode()).hexdigest() == digest


def test_the_scale_part_runs_every_arm_on_the_grid_at_100_m_cells(tmp_path):
    d = radio.design(False, tmp_path, ("grid",))
    tasks = radio._scale_tasks(d)
    # 8 arms x (base + rendezvous) x 4 robot counts x 20 seeds
    assert len(tasks) == len(radio.SCALE_ARMS) * 2 * 4 * 20 == 1280
    assert len({t.key for t in tasks}) == len(tasks)
    assert not {t.key for t in tasks} & {t.key for t in radio._tasks(d)}
    assert all(t.params["cell_size"] == 100.0 and t.params["body"] == "grid" for t in tasks)
    labels = {radio.scale_label(t.params) for t in tasks}
    assert labels == set(radio.SCALE_ARMS)
    timed = [t for t in tasks if t.params.get("exchange") == "timed"]
    assert {radio.scale_label(t.params) for t in timed} == {"uhf 5 W, timed", "wifi 0.1 W, timed"}
    # the quick design has no scale part; the full one has both parts unless told
    assert radio.parts_of(True, None) == ("f4",) and radio.parts_of(False, None) == radio.PARTS


def _scale_rows(d, reverse: str) -> list[dict]:
    """Made-up scale runs: F4 in the paper's direction except on arm ``reverse``; the
    ``uhf 50 W`` runs are the range-only runs exactly."""
    rng = np.random.default_rng(2)
    rows, ref = [], {}
    for t in radio._scale_tasks(d):
        p = t.params
        label = radio.scale_label(p)
        base = p["strategy"] == "base"
        row = effects.run_row("exploration", p, t.seed, effects.OK, None, {})
        unique = 100.0 if base else (300.0 if label == reverse else 50.0)
        row.update(
            sweep="radio",
            radio=label,
            meeting="paper",
            termination="completed",
            completed=True,
            steps=(300.0 if base else 200.0) + rng.normal(0, 5),
            moves_per_cell=(1.5 if base else 1.2) / p["robots"] + rng.normal(0, 0.01),
            mean_unique=unique * (1 + rng.normal(0, 0.05)),
            requests=0,
            exchanges=10,
            aborted_meetings=0,
            exchange_s="",
        )
        k = (p["strategy"], p["robots"], t.seed)
        if label == "range only":
            ref[k] = row
        rows.append(row)
    for row in rows:
        if row["radio"] == "uhf 50 W":
            r = ref[(row["strategy"], row["robots"], row["seed"])]
            row.update({m: r[m] for m in ("steps", "moves_per_cell", "mean_unique")})
    return rows


def test_an_arm_that_reverses_f4_at_scale_is_named_in_the_statement(tmp_path):
    d = replace(radio.design(False, tmp_path, ("grid",)), seeds=6)
    rows = _scale_rows(d, "wifi 0.1 W")
    comps, findings = radio.scale_analyse(d, rows)
    verdict = {f["finding"]: f["verdict"] for f in findings}
    assert verdict["F4 [wifi 0.1 W]"] == "reverses"
    kept = [c for c in comps if c.finding in ("F4 [uhf 5 W]", "F1 [wifi 0.1 W]")]
    assert len(kept) == 8 and all(radio._holds(c.verdict) for c in kept)
    assert len(findings) == 4 * (len(radio.SCALE_ARMS) - 1)
    text = radio.scale_statement(d, rows, comps, None)
    f4 = next(line for line in text.splitlines() if line.startswith("- **F4**"))
    kept_under = f4.rsplit("; kept under ", 1)[1].split(". ")[0].split("; ")
    assert "not kept under wifi 0.1 W (reverses at 2, 3, 4, 5)" in f4
    assert kept_under == [a for a in radio.SCALE_ARMS if a not in ("range only", "wifi 0.1 W")]
    assert next(x for x in text.splitlines() if x.startswith("- **F1**")).endswith(
        "not a range-only result."
    )
    table = {r["arm"]: r for r in radio.scale_verdict_rows(rows, findings)}
    assert table["uhf 50 W"]["runs identical to range only"] == "48/48"
    assert table["uhf 5 W"]["runs identical to range only"] == "0/48"
    files = radio.write_scale_outputs(tmp_path, d, rows, wall=3.0)
    for name in files:
        assert name.startswith("scale_") and (tmp_path / name).stat().st_size > 0
    assert not (tmp_path / "radio.md").exists()  # the F4 question's files are not touched


def test_the_committed_scale_block_is_the_analysis_of_the_committed_runs():
    from marsbullet.core.docblocks import block

    root = Path(__file__).resolve().parents[2]
    ref = root / "experiments" / "radio" / "reference_grid"
    page = (root / "docs" / "radio.md").read_text()
    expected = (ref / "scale_docs_block.md").read_text().strip("\n")
    assert block(page, radio.scale_docs_block()) == expected
    d = radio.design(False, ref, ("grid",))
    rows = radio._read_runs(ref / "scale_runs.csv")
    assert len(rows) == len(radio._scale_tasks(d))
    summary = __import__("json").loads((ref / "scale_summary.json").read_text())
    comps, findings = radio.scale_analyse(d, rows)
    small = radio._small_rows(ref)
    text = radio.scale_docs_text(d, rows, comps, findings, summary, small)
    assert text.strip("\n") == expected


@pytest.mark.parametrize(
    "argv, field",
    [
        (["radio", "--quick", "--part", "scale"], "--part"),  # no 10 km site in the quick one
        (["radio", "--part", "f4,f4"], "--part"),
        (["radio", "--part", "all"], "--part"),
        (["exploration", "--part", "scale"], "--part"),
    ],
)
def test_bad_parts_are_refused_before_any_run(tmp_path, capfd, argv, field):
    from marsbullet.cli.main import main

    out = tmp_path / "o"
    try:
        code = main(["reproduce", *argv, "--out", str(out)])
    except SystemExit as exc:
        code = int(exc.code or 0)
    err = capfd.readouterr().err
    assert code == 2 and field in err and len(err.strip().splitlines()) == 1
    assert not (out / "stores").exists()
