"""The HTML report of a store with kept traces, opened from disk in headless Chromium."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from marsbullet.report.html import build_html, selftest_json

SWEEP = """name = "html"
command = "explore"
seeds = 1
[fixed]
map = "random"
size = [10, 10]
connection_time = 20.0
[grid]
robots = [1, 2]
"""


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def dump_dom(url: str, profile) -> str:
    """The page's DOM after load, from headless Chromium (virtual time: no real waiting)."""
    cmd = [
        _chromium(),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--mute-audio",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=10000",
        "--dump-dom",
        url,
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


@pytest.fixture(scope="module")
def report_page(tmp_path_factory):
    from marsbullet.sweep import load_sweep, run_sweep

    root = tmp_path_factory.mktemp("store")
    sweep_file = root.parent / "html.toml"
    sweep_file.write_text(SWEEP)
    out = root / "results"
    run_sweep(load_sweep(sweep_file), out, workers=0, progress=False, keep_traces=True)
    assert len(list((out / "traces").glob("*.npz"))) == 2
    return build_html(out)


def test_page_links_videos_relatively(report_page):
    text = report_page.read_text()
    assert 'src="videos/' in text and "data:image/png;base64," in text
    assert len(list((report_page.parent / "videos").glob("*.mp4"))) == 2
    assert "robots" in text  # each video shows its run's parameters


def test_report_cli_html(report_page, capsys):
    from marsbullet.cli.main import main

    store = report_page.parent.parent
    assert main(["report", str(store), "--html"]) == 0
    assert report_page.exists()


@pytest.mark.skipif(_chromium() is None, reason="chromium is not installed")
def test_report_renders_in_chromium(report_page, tmp_path):
    dom = dump_dom(report_page.as_uri(), tmp_path / "profile")
    assert "<h1>marsbullet report" in dom
    result = selftest_json(dom)
    assert result["images"] > 0
    assert result["images_ok"] == result["images"], result
    assert len(result["videos"]) == 2
    for video in result["videos"]:
        assert video["error"] is None, video
        assert video["readyState"] >= 2, video
        assert video["duration"] and video["duration"] > 0, video


@pytest.mark.skipif(_chromium() is None, reason="chromium is not installed")
def test_page_leads_with_the_study_and_folds_what_never_changed(report_page, tmp_path):
    """As a browser shows it: the explore command's own metrics (``REPORT_METRICS``) are the
    first figures; metrics without faults are 0 in every run, so they are rows of the open
    "same in every run" table and have no figure."""
    import re

    from marsbullet.missions.exploration import REPORT_METRICS

    dom = dump_dom(report_page.as_uri(), tmp_path / "profile")
    figures = re.findall(r'<img class="fig[^"]*" alt="([^"]+)"', dom)
    assert figures[0] == f"explore_{REPORT_METRICS[0]}_vs_robots", figures
    assert figures.index("explore_elapsed_s_vs_robots") > len(figures) // 2  # the cost: late
    start = dom.index('<h3 id="same-explore">')
    table = dom[start : dom.index("</table>", start)]
    for metric in ("dropped_links", "cells_lost"):  # no faults in this sweep: always 0
        assert f"<td>{metric}</td>" in table, table
        assert not any(f.startswith(f"explore_{metric}_") for f in figures)
    assert "<details" not in dom[start - 200 : start]  # open, not folded away


def _study_page(tmp_path):
    from marsbullet.report.study_html import build_study_html

    root = Path(__file__).resolve().parents[2] / "experiments" / "validation" / "reference_quick"
    copy = tmp_path / "reference_quick"
    shutil.copytree(root, copy, ignore=shutil.ignore_patterns("index.html"))
    return copy, build_study_html(copy)


def test_the_study_page_leads_with_the_effects_figure_then_the_findings(tmp_path):
    import base64
    import re

    copy, page = _study_page(tmp_path)
    text = page.read_text()
    images = re.findall(
        r'<img class="[^"]*" alt="([^"]+)" src="data:image/png;base64,([^"]+)"', text
    )
    assert images[0][0] == "effects"
    assert base64.b64decode(images[0][1]) == (copy / "effects.png").read_bytes()
    assert {alt for alt, _ in images} == {p.stem for p in copy.glob("*.png")}  # every figure
    # the findings table open, before the figures after effects; the run table folded
    assert text.index("<h2>findings") < text.index("<h2>figures")
    assert "<details><summary><h3>every run of the design</h3>" in text
    first_finding = (copy / "findings.csv").read_text().splitlines()[1].split(",")[0]
    assert f"<td>{first_finding}</td>" in text


@pytest.mark.skipif(_chromium() is None, reason="chromium is not installed")
def test_the_study_page_renders_in_chromium(tmp_path):
    _, page = _study_page(tmp_path)
    result = selftest_json(dump_dom(page.as_uri(), tmp_path / "profile"))
    assert result["images"] > 1 and result["images_ok"] == result["images"], result
