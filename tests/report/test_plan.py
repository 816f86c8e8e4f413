"""The analysis plan in docs/validation.md is the plan the code runs (marsbullet/studies/plan.py):
the docs tables are parsed and checked against the module's constants, so they cannot drift."""

from pathlib import Path

from marsbullet.studies import plan

DOCS = Path(__file__).resolve().parents[2] / "docs" / "validation.md"


def _tables(section: str) -> list[list[list[str]]]:
    """The Markdown tables of one ``##`` section, each as rows of cells (header first)."""
    text = DOCS.read_text(encoding="utf-8").split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    tables, rows = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            if not set(line) <= set("|-: "):
                rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif rows:
            tables.append(rows)
            rows = []
    return tables


def _plan_tables():
    """The plan's three tables (constants, robots, findings), found by their first header."""
    tables = {t[0][0]: t for t in _tables("Analysis plan")}
    return [tables["item"], tables["sweep"], tables["finding"]]


def _counts(text: str) -> tuple[int, ...]:
    return tuple(int(v) for v in text.split(","))


def test_the_constants_are_the_plans():
    rows = {r[0]: r[1] for r in _plan_tables()[0][1:]}
    assert float(rows["interval level"]) == plan.LEVEL
    assert float(rows["family-wise error rate"]) == plan.ALPHA
    assert rows["test per component"] == plan.TEST
    assert rows["rank test beside every t"] == plan.RANK_TEST
    assert int(rows["plan version"]) == plan.VERSION
    assert rows["correction"] == plan.CORRECTION
    seeds = dict(part.split() for part in rows["seeds, full design"].split(", "))
    assert {k: int(v) for k, v in seeds.items()} == plan.SEEDS
    assert int(rows["seeds, quick"]) == plan.QUICK_SEEDS
    assert rows["completion interval"] == plan.COMPLETION_CI
    assert rows["time to finish"] == plan.TIME_TO_FINISH


def test_the_robot_counts_are_the_plans():
    rows = _plan_tables()[1][1:]
    assert {r[0]: _counts(r[1]) for r in rows} == plan.ROBOTS
    assert {r[0]: _counts(r[2]) for r in rows} == plan.QUICK_ROBOTS


def test_every_finding_is_the_plans():
    head, *rows = _plan_tables()[2]
    assert [r[0] for r in rows] == [f.key for f in plan.FINDINGS]
    for row, f in zip(rows, plan.FINDINGS, strict=True):
        cells = dict(zip(head, row, strict=True))
        assert cells["sweep"] == f.sweep, f.key
        assert cells["metric"] == f.metric, f.key
        assert cells["effect per seed (> 0 = the paper's direction)"] == f.effect, f.key
        assert cells["baseline"] == f.baseline, f.key
        assert cells["components"] == f.components, f.key
        assert cells["over components"] == f.over, f.key
        assert float(cells["margin δ"]) == f.margin, f.key
        assert tuple(cells["sides"].split(" / ")) == f.sides, f.key


def test_f1_and_f2_are_path_length_in_cells_on_both_bodies():
    for key in ("F1", "F2"):
        f = plan.finding(key)
        assert f.metric == "path_per_cell" and f.fallback == "moves_per_cell"
    assert plan.post_hoc({}) and plan.post_hoc({"plan_version": 1})
    assert not plan.post_hoc({"plan_version": plan.VERSION})
