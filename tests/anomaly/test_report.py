import csv

import numpy as np

from marsbullet.report.anomaly import (
    band_rows,
    bands,
    figure_4_5,
    figure_single_run,
    series,
    write_csv,
)
from marsbullet.runs import get_command


def test_bands_are_nan_aware_quartiles():
    v = np.array([[1.0, np.nan, np.nan], [2.0, 4.0, np.nan], [3.0, 8.0, np.nan], [4.0, 6.0, 1.0]])
    b = bands(v)
    np.testing.assert_allclose(b["median"][:2], [2.5, 6.0])
    np.testing.assert_allclose(b["q25"][:2], [1.75, 5.0])
    np.testing.assert_allclose(b["q75"][:2], [3.25, 7.0])
    assert list(b["n"]) == [4, 3, 1] and b["median"][2] == 1.0
    assert np.isnan(bands(np.full((2, 1), np.nan))["median"][0])
    assert series([{"k": [1, None]}], "k")[0, 1] != series([{"k": [1, None]}], "k")[0, 1]


def test_figures_and_csv_are_written(tmp_path):
    cmd = get_command("anomaly")
    runs = {
        (2, share): [cmd.run({"robots": 2, "share": share, "steps": 12}, s) for s in range(2)]
        for share in (True, False)
    }
    figure_4_5(runs, tmp_path / "f.png")
    figure_single_run(runs[(2, True)][0], tmp_path / "s.png", steps=(0, 5, 11))
    rows = band_rows({"a": runs[(2, True)]}, ["distance_error"])
    write_csv(rows, tmp_path / "b.csv")
    assert (tmp_path / "f.png").stat().st_size > 10_000
    assert (tmp_path / "s.png").stat().st_size > 10_000
    with open(tmp_path / "b.csv") as fh:
        got = list(csv.DictReader(fh))
    assert len(got) == 12 and got[0]["group"] == "a" and int(got[0]["n"]) == 2
    d = series(runs[(2, True)], "distance_error")[:, 3]
    assert float(got[3]["median"]) == np.float64(f"{np.median(d):.6g}")
