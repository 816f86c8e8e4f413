"""One self-contained HTML page per results store (``marsbullet report DIR --html``).

The page embeds the report's figures (PNG as base64 data URIs) in the report's order — the
study's own metrics first — then the metrics that were the same in every run as one open table,
and the long tables folded (HTML). It shows the videos of runs that kept a trace
(``DIR/traces/<key>.npz``, see ``sweep --keep-traces``): each trace is rendered to
``videos/<key>.mp4`` next to the page and referenced relatively, so the page works opened from
disk (file://). A small inline script checks on load that every image decoded and every video
can play, and writes the result as JSON into ``<pre id="selftest">`` (what the browser test
reads).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

import pandas as pd

from marsbullet.report.sweep import CommandReport, Report, build_report

PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>{title}</title>
<style>
body {{ font: 14px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 1100px;
       padding: 0 1em; color: #222; }}
table {{ border-collapse: collapse; margin: .5em 0 1.5em; font-size: 12px; }}
th, td {{ border: 1px solid #ccc; padding: 2px 6px; text-align: right; }}
th {{ background: #f2f2f2; }}
img.fig {{ max-width: 100%; border: 1px solid #ddd; margin: .5em 0; }}
.video {{ display: inline-block; vertical-align: top; margin: 0 1em 1.5em 0; }}
.video table {{ font-size: 11px; }}
pre#selftest {{ color: #888; font-size: 11px; white-space: pre-wrap; word-break: break-all; }}
.constants td:first-child {{ text-align: left; }}
summary {{ cursor: pointer; }} summary h3 {{ display: inline; }}
img.fig {{ width: 48%; }} img.fig.wide {{ width: 97%; }}
</style></head><body>
<h1>{title}</h1>
<p>{summary}</p>
{body}
<pre id="selftest">pending</pre>
<script>
// Self-test for headless browsers: every figure decoded, every video playable.
(function () {{
  function report() {{
    var imgs = Array.prototype.slice.call(document.querySelectorAll("img"));
    var vids = Array.prototype.slice.call(document.querySelectorAll("video"));
    var out = {{
      images: imgs.length,
      images_ok: imgs.filter(function (i) {{ return i.complete && i.naturalWidth > 0; }}).length,
      videos: vids.map(function (v) {{
        return {{src: v.getAttribute("src"), readyState: v.readyState,
                 duration: isFinite(v.duration) ? v.duration : null,
                 error: v.error ? v.error.code : null}};
      }})
    }};
    document.getElementById("selftest").textContent = JSON.stringify(out);
  }}
  function ready() {{
    var vids = document.querySelectorAll("video");
    for (var i = 0; i < vids.length; i++) {{
      if (vids[i].readyState < 2 && !vids[i].error) return false;
    }}
    return true;
  }}
  window.addEventListener("load", function () {{
    var tries = 0;
    (function poll() {{
      report();
      if (!ready() && tries++ < 100) setTimeout(poll, 50);
    }})();
  }});
}})();
</script>
</body></html>
"""


#: A figure wider than one panel (4.2 in at 110 dpi, ~460 px) takes the page's full width.
WIDE_PX = 600


def _png_width(path: Path) -> int:
    head = path.read_bytes()[:24]  # the IHDR chunk: width is bytes 16-20
    return int.from_bytes(head[16:20], "big") if head[:8] == b"\x89PNG\r\n\x1a\n" else 0


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _table(path: Path, max_rows: int = 300) -> str:
    frame = pd.read_csv(path)
    extra = ""
    if len(frame) > max_rows:
        extra = f"<p>({len(frame) - max_rows} more rows in {html.escape(path.name)})</p>"
        frame = frame.head(max_rows)
    return frame.to_html(index=False, float_format=lambda v: f"{v:.4g}", border=0) + extra


def _about(detail: CommandReport, anchor: str) -> str:
    """One paragraph: what was swept, and which metrics lead and why."""
    from marsbullet.sweep.store import PARAM_PREFIX

    def names(cols: list[str]) -> str:
        return ", ".join(f"<code>{html.escape(c.removeprefix(PARAM_PREFIX))}</code>" for c in cols)

    parts = [f"Swept: {names(detail.swept) or 'nothing'}."]
    if detail.first:
        parts.append(f"First, the study's metrics (named by the {detail.first_from}):")
        parts.append(names(detail.first) + ".")
    if detail.constants is not None:
        parts.append(f'Metrics that never changed: <a href="#{html.escape(anchor)}">a table</a>.')
    return '<p class="about">' + " ".join(parts) + "</p>"


def _params_table(params: dict[str, Any]) -> str:
    rows = "".join(
        f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>"
        for k, v in sorted(params.items())
    )
    return f"<table>{rows}</table>"


def _run_params(root: Path) -> dict[str, dict[str, Any]]:
    """key -> {command, seed, param...} of every finished run in the store."""
    from marsbullet.sweep.store import PARAM_PREFIX, load_summary

    try:
        summary = load_summary(root)
    except Exception:  # no store: a folder of traces only
        return {}
    out: dict[str, dict[str, Any]] = {}
    for row in summary.to_dict("records"):
        params = {
            k[len(PARAM_PREFIX) :]: v
            for k, v in row.items()
            if k.startswith(PARAM_PREFIX) and not (isinstance(v, float) and v != v)
        }
        out[str(row["key"])] = {"command": row.get("command"), "seed": row.get("seed"), **params}
    return out


def run_traces(root: Path, keys: set[str] | None = None) -> tuple[list[Path], list[Path]]:
    """The kept traces of ``root/traces`` (not dotfiles: temporary names of writers killed
    mid-trace): (those of a run in ``keys``, those of no run). ``keys`` None: every trace is a
    run's (a folder of traces without a store)."""
    traces = sorted(p for p in (root / "traces").glob("*.npz") if not p.name.startswith("."))
    if keys is None:
        return traces, []
    return [p for p in traces if p.stem in keys], [p for p in traces if p.stem not in keys]


def render_videos(
    root: Path,
    out: Path,
    view: str = "top",
    size: tuple[int, int] = (480, 360),
    keys: set[str] | None = None,
) -> list[tuple[Path, str]]:
    """Render the traces of ``root/traces`` whose key is a run's (``keys``; None: all) to
    ``out/videos/<key>.mp4`` (kept if newer than its trace); returns (video, key) pairs."""
    from marsbullet.video.render import render_trace

    traces, _ = run_traces(root, keys)
    done = []
    for trace in traces:
        video = out / "videos" / f"{trace.stem}.mp4"
        if not video.exists() or video.stat().st_mtime < trace.stat().st_mtime:
            render_trace(trace, video, view=view, size=size, fps=15.0)
        done.append((video, trace.stem))
    return done


def build_html(
    root: str | Path,
    out: str | Path | None = None,
    report: Report | None = None,
    videos: bool = True,
    **report_kw: Any,
) -> Path:
    """Write ``index.html`` (tables, figures, videos) for the store at ``root``; returns it."""
    root = Path(root)
    report = report or build_report(root, out, **report_kw)
    page_dir = report.out
    body: list[str] = []
    # What people look at first: the videos, then each command's figures; the long metric
    # tables follow, folded (one click opens them).
    if videos:
        params = _run_params(root)
        pairs = render_videos(root, page_dir, keys=set(params) if params else None)
        if pairs:
            body.append("<h2>videos</h2>")
        shown = [params.get(key, {}) for _, key in pairs]
        varying = sorted({k for d in shown for k in d if len({str(e.get(k)) for e in shown}) > 1})

        def by_label(pair: tuple[Path, str]) -> list[tuple[int, Any]]:
            # in the order of their labels (seeds as numbers), not of their run keys
            info = params.get(pair[1], {})
            vals = [info.get(k) for k in varying]
            return [(0, v) if isinstance(v, (int, float)) else (1, str(v)) for v in vals]

        for video, key in sorted(pairs, key=by_label):
            rel = video.relative_to(page_dir).as_posix()
            info = params.get(key, {})
            # label a video by what differs between the runs shown (the run key is in the table)
            label = ", ".join(f"{k} {info.get(k)}" for k in varying) or key
            body.append(
                '<div class="video">'
                f'<video controls muted loop preload="auto" width="480" src="{html.escape(rel)}">'
                "</video>"
                f"<details><summary>{html.escape(label)}</summary>"
                f"<code>{html.escape(key)}</code>"
                f"{_params_table(info)}</details></div>"
            )
    for command in report.commands:
        body.append(f"<h2><code>{html.escape(command)}</code></h2>")
        detail = report.details.get(command)
        if detail is not None:
            body.append(_about(detail, f"same-{command}"))
        figs = [p for p in report.files if p.suffix == ".png" and p.stem.startswith(command)]
        if figs:
            body.append("<h3>figures</h3>")
        for fig in figs:  # in the report's order: the study's own metrics first
            wide = " wide" if _png_width(fig) > WIDE_PX else ""  # several panels: full width
            body.append(
                f'<img class="fig{wide}" alt="{html.escape(fig.stem)}" src="{_data_uri(fig)}">'
            )
        constants = detail.constants if detail is not None else None
        if constants is not None:  # small, and it answers "what did not change": open
            body.append(
                f'<h3 id="{html.escape("same-" + command)}">same in every run</h3>'
                "<p>One value in every finished run that records the metric (runs: how many "
                "do); no figure for these.</p>"
                '<div class="constants">' + _table(constants) + "</div>"
            )
        for path in report.files:
            if not path.stem.startswith(command) or path.suffix != ".csv" or path == constants:
                continue
            title = path.stem[len(command) :].strip("_").replace("_", " ")
            body.append(
                f"<details><summary><h3>{html.escape(title)}</h3></summary>"
                + _table(path)
                + "</details>"
            )
    title = f"marsbullet report: {root.name}"
    summary = (
        f"{report.runs} runs of {', '.join(report.commands) or 'nothing'}; "
        f"generated from <code>{html.escape(str(root))}</code>."
    )
    path = page_dir / "index.html"
    path.write_text(PAGE.format(title=html.escape(title), summary=summary, body="\n".join(body)))
    return path


def selftest_json(dom: str) -> dict[str, Any]:
    """The self-test result a browser wrote into the page's ``<pre id="selftest">``."""
    start = dom.find('<pre id="selftest">')
    if start < 0:
        raise ValueError("no selftest element in the page")
    text = dom[start + len('<pre id="selftest">') : dom.find("</pre>", start)]
    return json.loads(html.unescape(text))
