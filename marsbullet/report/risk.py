"""Tables and figures of the risk study (``marsbullet reproduce risk``, docs/faults.md).

Takes the study's summary rows (lists of dicts) and draws; never imports the simulation.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

COLORS = {"base": "tab:red", "rendezvous": "tab:blue"}


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    if not rows:
        path.write_text("")
        return
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def markdown(losses: list[dict[str, Any]], drops: list[dict[str, Any]], seeds: int) -> str:
    """Both tables as markdown."""
    lines = [
        f"# Risk study: one robot lost at a uniform time ({seeds} seeds per cell, rugged map, "
        "connectionTime 400, grid body)",
        "",
        "proxy = time-averaged mean unique data per robot of the fault-free run over the loss "
        "window (the paper's Figs 6-7 quantity); lost = data only the lost robot held; extra = "
        "paired with the fault-free run of the same seed (completed pairs only); ± = standard "
        "error of the mean",
        "",
        "| strategy | robots | proxy | lost | lost / data | cells lost | completed | "
        "fault-free steps | extra steps | extra % | extra moves | aborted meetings |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in losses:
        lines.append(
            f"| {r['strategy']} | {r['robots']} | {r['proxy_unique_at_risk']:.1f} ± "
            f"{r['proxy_sem']:.1f} | {r['lost_unique_data']:.1f} ± {r['lost_sem']:.1f} | "
            f"{r['lost_pct_of_data']:.1f} % | {r['cells_lost']:.1f} | "
            f"{r['completed']}/{r['runs']} | {r['baseline_steps']:.0f} | "
            f"{_num(r['extra_steps'])} ± {r['extra_steps_sem']:.0f} | "
            f"{_num(r['extra_steps_pct'], '.1f')} | {_num(r['extra_moves'])} | "
            f"{r['aborted_meetings']:.2f} |"
        )
    lines += [
        "",
        "# Link dropout (every link check fails with probability p)",
        "",
        "| strategy | robots | p | completed | steps | moves per cell | unique at risk | "
        "peak unique | exchanges | dropped links | aborted meetings |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in drops:
        lines.append(
            f"| {r['strategy']} | {r['robots']} | {r['dropout']:g} | {r['completed']}/{r['runs']} "
            f"| {r['steps']:.0f} | {r['moves_per_cell']:.3f} | {r['unique_at_risk']:.1f} | "
            f"{r['peak_unique']:.0f} | {r['exchanges']:.1f} | {r['dropped_links']:.1f} | "
            f"{r['aborted_meetings']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def _num(value: float, fmt: str = ".0f") -> str:
    return "–" if value != value else format(value, fmt)  # NaN: no completed pair


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def loss_figure(rows: list[dict[str, Any]], path: Path) -> None:
    """Three panels against robot count: proxy vs real data lost, extra ticks to finish,
    cells lost that had to be seen again."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4))
    for s, color in COLORS.items():
        sel = sorted((r for r in rows if r["strategy"] == s), key=lambda r: r["robots"])
        if not sel:
            continue
        n = [r["robots"] for r in sel]
        axes[0].errorbar(
            n,
            [r["lost_unique_data"] for r in sel],
            yerr=[r["lost_sem"] for r in sel],
            color=color,
            marker="o",
            capsize=3,
            label=f"{s}: lost for real",
        )
        axes[0].plot(
            n,
            [r["proxy_unique_at_risk"] for r in sel],
            color=color,
            ls="--",
            marker="x",
            label=f"{s}: proxy (unique data at risk)",
        )
        done = [r for r in sel if r["extra_steps"] == r["extra_steps"]]
        axes[1].errorbar(
            [r["robots"] for r in done],
            [r["extra_steps"] for r in done],
            yerr=[r["extra_steps_sem"] for r in done],
            color=color,
            marker="o",
            capsize=3,
            label=s,
        )
        axes[2].plot(n, [r["cells_lost"] for r in sel], color=color, marker="o", label=s)
    titles = (
        "data lost when one robot fails (symlog)",
        "extra ticks to finish (vs fault-free)",
        "cells lost, seen again (symlog)",
    )
    ylabels = ("data units", "ticks", "cells")
    # one robot under rendezvous never transfers: it loses everything, orders of magnitude more
    for ax in (axes[0], axes[2]):
        ax.set_yscale("symlog", linthresh=10)
    if any(r["completed"] == 0 for r in rows):
        axes[1].annotate(
            "1 robot: no run completes (its only robot is lost)",
            xy=(0.02, 0.02),
            xycoords="axes fraction",
            fontsize=8,
            color="0.35",
        )
    for ax, title, ylabel in zip(axes, titles, ylabels, strict=True):
        ax.set_title(title)
        ax.set_xlabel("robots")
        ax.set_ylabel(ylabel)
        ax.set_xticks(sorted({r["robots"] for r in rows}))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("One robot lost at a uniformly random tick — rugged map, connectionTime 400")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def dropout_figure(rows: list[dict[str, Any]], path: Path) -> None:
    """Steps, unique data at risk and exchanges against the dropout rate; one line per robot
    count (2-5), one colour per strategy."""
    plt = _plt()
    metrics = (("steps", "ticks to finish"), ("unique_at_risk", "mean unique data at risk"))
    metrics += (("exchanges", "exchanges"),)
    fig, axes = plt.subplots(1, 3, figsize=(14, 5.0))
    styles = {2: ":", 3: "-.", 4: "--", 5: "-"}
    for ax, (key, title) in zip(axes, metrics, strict=True):
        for s, color in COLORS.items():
            for n, ls in styles.items():
                sel = sorted(
                    (r for r in rows if r["strategy"] == s and r["robots"] == n),
                    key=lambda r: r["dropout"],
                )
                if sel:
                    ax.plot(
                        [r["dropout"] for r in sel],
                        [r[key] for r in sel],
                        color=color,
                        ls=ls,
                        marker="o",
                        ms=3,
                        label=f"{s}, {n} robots",
                    )
        ax.set_title(title)
        ax.set_xlabel("link dropout probability p")
        ax.set_xticks(sorted({r["dropout"] for r in rows}))
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)  # below: no data hidden
    fig.suptitle("Link dropout — rugged map, connectionTime 400 (mean over seeds)")
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)
