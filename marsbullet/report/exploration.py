"""Table I and Figs 6-7 of the paper from exploration run records.

What is drawn comes in as arguments: the records, the paper's values (``paper``: strategy ->
robots -> (mean, std)), the names of the connectionTime settings (``labels``: value -> name) and
which map and setting Table I shows. The study (:mod:`marsbullet.studies.exploration`) owns them.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: Paper values: strategy -> robot count -> (mean, std) of moves per cell seen.
PaperTable = Mapping[str, Mapping[int, tuple[float, float]]]


def record_params(rec: dict[str, Any]) -> dict[str, Any]:
    """A record's parameters: ``params`` (records written before it: ``inputs``)."""
    return rec["params"] if "params" in rec else rec["inputs"]


def connection_label(t: float, labels: Mapping[float, str] | None = None) -> str:
    """The name of connectionTime ``t`` in ``labels`` (e.g. "max"), else the number."""
    return (labels or {}).get(t, f"{t:g}")


def _key(rec: dict[str, Any], labels: Mapping[float, str] | None) -> tuple[str, str, int, str]:
    p = record_params(rec)
    return (p["map"], p["strategy"], p["robots"], connection_label(p["connection_time"], labels))


def group(
    records: list[dict[str, Any]], labels: Mapping[float, str] | None = None
) -> dict[tuple, list[dict[str, Any]]]:
    """Records by (map, strategy, robots, connectionTime label)."""
    out: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for rec in records:
        out[_key(rec, labels)].append(rec)
    return out


def summary_rows(
    records: list[dict[str, Any]],
    paper: PaperTable | None = None,
    labels: Mapping[float, str] | None = None,
) -> list[dict[str, Any]]:
    """One row per configuration: mean/std of moves per cell seen, steps, unique data, and the
    paper's mean/std where ``paper`` has the configuration."""
    rows = []
    for (m, s, n, c), recs in sorted(group(records, labels).items()):
        mpc = np.array([r["movement_per_cell"] for r in recs])
        ref = (paper or {}).get(s, {}).get(n)
        rows.append(
            {
                "map": m,
                "strategy": s,
                "robots": n,
                "connection_time": c,
                "runs": len(recs),
                "completed": sum(r["completed"] for r in recs),
                "moves_per_cell_mean": round(float(mpc.mean()), 4),
                "moves_per_cell_std": round(float(mpc.std(ddof=1)) if len(recs) > 1 else 0.0, 4),
                "paper_mean": ref[0] if ref else "",
                "paper_std": ref[1] if ref else "",
                "steps_mean": round(float(np.mean([r["steps"] for r in recs])), 1),
                "moves_total_per_cell_mean": round(
                    float(np.mean([r["moves_per_cell_total"] for r in recs])), 4
                ),
                "transfer_share_mean": round(
                    float(np.mean([r["transfer_share"] for r in recs])), 4
                ),
                "peak_unique_mean": round(
                    float(np.mean([max(r["mean_unique_data"]) for r in recs])), 1
                ),
            }
        )
    return rows


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def table_i_markdown(
    rows: list[dict[str, Any]], paper: PaperTable, map_name: str, connection: str
) -> str:
    """Table I side by side with the paper: 'ours (paper)' mean and std, and the gap."""
    sel = {
        (r["strategy"], r["robots"]): r
        for r in rows
        if r["map"] == map_name and r["connection_time"] == connection
    }
    robots = sorted({n for _, n in sel})
    lines = [
        f"Moves per cell seen — map {map_name}, connectionTime {connection} "
        "(ours vs paper; std in brackets)",
        "",
        "| strategy | " + " | ".join(f"{n} agent{'s' if n > 1 else ''}" for n in robots) + " |",
        "|---|" + "---|" * len(robots),
    ]
    for s in ("rendezvous", "base"):
        cells, gaps = [], []
        for n in robots:
            r = sel.get((s, n))
            if r is None or n not in paper.get(s, {}):
                cells.append("–")
                gaps.append("–")
                continue
            pm, ps = paper[s][n]
            cells.append(
                f"{r['moves_per_cell_mean']:.2f} ({r['moves_per_cell_std']:.3f}) vs "
                f"{pm:.2f} ({ps:.3f})"
            )
            gaps.append(f"{r['moves_per_cell_mean'] - pm:+.2f}")
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
        lines.append(f"| gap ({s}) | " + " | ".join(gaps) + " |")
    return "\n".join(lines) + "\n"


def _padded_mean(series: list[list[float]]) -> np.ndarray:
    """Mean over runs of series of unequal length; a finished run holds its final value."""
    length = max(len(s) for s in series)
    arr = np.array([s + [s[-1]] * (length - len(s)) for s in series], dtype=float)
    return arr.mean(axis=0)


def unique_data_figure(
    records: list[dict[str, Any]],
    map_name: str,
    path: Path,
    labels: Mapping[float, str] | None = None,
) -> None:
    """Figs 6/7: average unique data per robot over time; a row per connectionTime label,
    columns base/rendezvous, one line per robot count (2-5). Also writes the CSV beside it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = group(records, labels)
    conns = tuple(labels.values()) if labels else tuple(sorted({k[3] for k in groups}))
    fig, axes = plt.subplots(
        max(1, len(conns)), 2, figsize=(11, 7), sharex=True, sharey="row", squeeze=False
    )
    csv_rows = []
    for i, c in enumerate(conns):
        for j, s in enumerate(("base", "rendezvous")):
            ax = axes[i][j]
            for n in (2, 3, 4, 5):
                recs = groups.get((map_name, s, n, c))
                if not recs:
                    continue
                every = recs[0]["record_every"]
                mean = _padded_mean([r["mean_unique_data"] for r in recs])
                t = np.arange(mean.size) * every
                done = float(np.median([r["steps"] for r in recs]))
                # Single runs saw-tooth with every transfer; a ~200-step moving average shows
                # the trend the paper's figures show (raw series is in the CSV).
                win = max(1, min(mean.size, 200 // every))
                smooth = np.convolve(mean, np.ones(win) / win, mode="same")
                ax.plot(t, smooth, label=f"{n} robots (median end {done:.0f})")
                csv_rows.extend(
                    {
                        "map": map_name,
                        "connection_time": c,
                        "strategy": s,
                        "robots": n,
                        "step": int(tt),
                        "mean_unique_data": round(float(v), 2),
                    }
                    for tt, v in zip(t, mean, strict=True)
                )
            ax.set_title(f"{s}, connectionTime {c}")
            ax.grid(alpha=0.3)
            if i == len(conns) - 1:
                ax.set_xlabel("step")
            if j == 0:
                ax.set_ylabel("mean unique data per robot")
            ax.legend(fontsize=8)
    fig.suptitle(f"Average unique data over time — {map_name} map")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    if csv_rows:
        write_csv(csv_rows, path.with_suffix(".csv"))


def table_i_figure(
    rows: list[dict[str, Any]], path: Path, paper: PaperTable, map_name: str, connection: str
) -> None:
    """Moves per cell seen vs robot count, ours (error bars = std) against the paper's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for s, color in (("base", "tab:red"), ("rendezvous", "tab:blue")):
        sel = sorted(
            (
                r
                for r in rows
                if r["strategy"] == s
                and r["map"] == map_name
                and r["connection_time"] == connection
            ),
            key=lambda r: r["robots"],
        )
        if not sel:
            continue
        n = [r["robots"] for r in sel]
        ax.errorbar(
            n,
            [r["moves_per_cell_mean"] for r in sel],
            yerr=[r["moves_per_cell_std"] for r in sel],
            color=color,
            marker="o",
            capsize=3,
            label=f"{s} (marsbullet)",
        )
        ax.plot(
            n,
            [paper[s][k][0] if k in paper.get(s, {}) else np.nan for k in n],
            color=color,
            ls="--",
            marker="x",
            label=f"{s} (paper)",
        )
    ax.set_xticks(sorted({r["robots"] for r in rows}))
    ax.set_xlabel("robots")
    ax.set_ylabel("moves per cell seen")
    ax.set_title(f"Table I — {map_name}, connectionTime {connection}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
