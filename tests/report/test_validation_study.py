"""The validation study's sweeps parse for both designs, and the report stays simulation-free."""

import ast
from pathlib import Path

from marsbullet.studies.validation import design, sweep_texts, terrain_rows
from marsbullet.sweep import parse_sweep


def test_full_and_quick_sweeps_parse_and_are_paired(tmp_path):
    full = {n: parse_sweep(t, n) for n, t in sweep_texts(design(False, tmp_path)).items()}
    assert len(full["exploration"].tasks) == 2 * 2 * 5 * 5  # bodies x strategies x robots x seeds
    assert len(full["anomaly"].tasks) == 2 * 2 * 2 * 2 * 10
    quick = design(True, tmp_path)
    assert Path(quick.explore_map).exists() and Path(quick.anomaly_maps["flat"]).exists()
    for name, text in sweep_texts(quick).items():
        tasks = parse_sweep(text, name).tasks
        assert tasks and len({t.key for t in tasks}) == len(tasks)


def test_report_modules_do_not_import_the_simulation():
    root = Path(__file__).resolve().parents[2] / "marsbullet" / "report"
    for path in ("validation.py", "verdicts.py"):
        tree = ast.parse((root / path).read_text())
        names = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        bad = ("marsbullet.studies", "marsbullet.missions", "marsbullet.bodies")
        assert not [m for m in names if m and m.startswith(bad)], path


def test_terrain_rows_average_over_seeds():
    rec = {
        "params": {"radio_line_of_sight": True, "strategy": "base", "robots": 3},
        "exchanges": 2,
        "aborted_meetings": 0,
        "movement_per_cell": 0.5,
        "mean_unique_data": [1.0, 3.0],
        "series": {"max_unique_data": [4, 6]},
        "steps": 10,
        "completed": True,
    }
    rows = terrain_rows([rec, {**rec, "exchanges": 4}])
    assert rows[0]["exchanges"] == 3.0 and rows[0]["peak_unique"] == 6.0 and rows[0]["runs"] == 2
