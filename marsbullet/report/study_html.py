"""One self-contained HTML page for a validation study's output folder (``index.html``).

``reproduce validation`` writes it beside its tables: the effects figure first (each finding's
effect on both bodies with its interval, margin and verdict), the findings table open, then the
other figures, and the long tables folded. (Not committed with the reference folders: a page
per folder is ~2 MB of embedded figures, and the command writes it again.) Same page frame
and self-test as the sweep report (:mod:`marsbullet.report.html`), so the browser test reads
it the same way.
"""

from __future__ import annotations

import html
from pathlib import Path

from marsbullet.report.html import PAGE, WIDE_PX, _data_uri, _png_width, _table

#: Tables shown open (what the study says), then folded (what it rests on), in this order.
OPEN_TABLES = (("findings.csv", "findings: verdict per finding and component"),)
FOLDED_TABLES = (
    ("completion.csv", "completion and time to finish"),
    ("verdicts.csv", "verdicts, every component"),
    ("exploration_pairs.csv", "exploration runs, paired by seed"),
    ("lost_rovers.csv", "lost rovers"),
    ("terrain_comm.csv", "terrain and communication"),
    ("runs.csv", "every run of the design"),
)
FIRST_FIGURE = "effects.png"


def build_study_html(folder: str | Path, title: str | None = None) -> Path:
    """Write ``folder/index.html`` from the study outputs present in ``folder``; returns it."""
    folder = Path(folder)
    # text columns (verdicts, what was left out) read better left-aligned
    body: list[str] = ["<style>.findings td { text-align: left; }</style>"]
    figures = sorted(p for p in folder.glob("*.png") if p.name != FIRST_FIGURE)
    first = folder / FIRST_FIGURE
    if first.is_file():  # what a reader looks at first: every finding's effect on both bodies
        img = f'<img class="fig wide" alt="effects" src="{_data_uri(first)}">'
        body.append(f"<h2>effects</h2>{img}")
    for name, caption in OPEN_TABLES:
        if (folder / name).is_file() and (folder / name).stat().st_size:
            body.append(
                f'<h2>{html.escape(caption)}</h2><div class="findings">'
                + _table(folder / name)
                + "</div>"
            )
    if figures:
        body.append("<h2>figures</h2>")
    for fig in figures:
        wide = " wide" if _png_width(fig) > WIDE_PX else ""
        body.append(f'<img class="fig{wide}" alt="{html.escape(fig.stem)}" src="{_data_uri(fig)}">')
    for name, caption in FOLDED_TABLES:
        path = folder / name
        if path.is_file() and path.stat().st_size:  # an empty CSV: nothing of that kind ran
            body.append(
                f"<details><summary><h3>{html.escape(caption)}</h3></summary>"
                + _table(path)
                + "</details>"
            )
    title = title or f"marsbullet validation study: {folder.name}"
    summary = (
        f"Paired grid vs physics verdicts from <code>{html.escape(str(folder))}</code> "
        "(docs/validation.md: the analysis plan and how to read them)."
    )
    page = folder / "index.html"
    page.write_text(PAGE.format(title=html.escape(title), summary=summary, body="\n".join(body)))
    return page


__all__ = ["build_study_html"]
