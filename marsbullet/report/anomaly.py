"""Figures and tables for the anomaly mission (paper Figs 3–5 and the study beyond them).

Works on run records of :mod:`marsbullet.missions.anomaly` (lists of per-step errors, tracks,
predictions). Matplotlib with the Agg backend: nothing here needs a display.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from marsbullet.fields import DustDevil, make_field

SHARED_COLOUR, ALONE_COLOUR = "tab:blue", "tab:red"  # the paper's colours


def series(records: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    """(runs, steps) array of ``key``; None (no prediction / not comparable) becomes NaN."""
    return np.array([[np.nan if v is None else v for v in r[key]] for r in records], float)


def bands(values: np.ndarray) -> dict[str, np.ndarray]:
    """Per-step median and interquartile range over runs, ignoring NaN; n = runs counted."""
    n = np.sum(~np.isnan(values), axis=0)
    out = {"median": np.full(values.shape[1], np.nan), "q25": None, "q75": None, "n": n}
    q = np.full((3, values.shape[1]), np.nan)
    ok = n > 0
    if ok.any():
        q[:, ok] = np.nanpercentile(values[:, ok], [25, 50, 75], axis=0)
    out["q25"], out["median"], out["q75"] = q
    return out


def band_rows(groups: Mapping[str, Sequence[Mapping[str, Any]]], keys: Sequence[str]) -> list[dict]:
    """Long-format rows (group, metric, step, median, q25, q75, n) for a CSV."""
    rows = []
    for label, records in groups.items():
        for key in keys:
            b = bands(series(records, key))
            for step in range(len(b["median"])):
                rows.append(
                    {
                        "group": label,
                        "metric": key,
                        "step": step,
                        "median": _num(b["median"][step]),
                        "q25": _num(b["q25"][step]),
                        "q75": _num(b["q75"][step]),
                        "n": int(b["n"][step]),
                    }
                )
    return rows


def _num(v: float) -> str:
    return "" if not np.isfinite(v) else f"{v:.6g}"


def write_csv(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        if not rows:
            return
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def plot_bands(
    ax: plt.Axes,
    groups: Mapping[str, tuple[Sequence[Mapping[str, Any]], str]],
    key: str,
    ylabel: str,
    title: str = "",
    log: bool = False,
    floor: float = 1e-3,
) -> None:
    """Median line and IQR band per group; ``groups`` maps label -> (records, colour).

    On a log axis values below ``floor`` (e.g. an exact fit's 1e-9 m) are drawn at ``floor``.
    """
    for label, (records, colour) in groups.items():
        values = series(records, key)
        if log:
            values = np.where(np.isnan(values), np.nan, np.maximum(values, floor))
        b = bands(values)
        steps = np.arange(len(b["median"]))
        ax.plot(steps, b["median"], color=colour, lw=1.6, label=label)
        ax.fill_between(steps, b["q25"], b["q75"], color=colour, alpha=0.2, lw=0)
    ax.set_xlabel("step")
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def figure_4_5(
    runs: Mapping[tuple[int, bool], Sequence[Mapping[str, Any]]],
    path: Path,
    suptitle: str = "",
    units: str = "V*m",
) -> None:
    """The paper's Figs 4–5: rows = robot counts, columns = distance / strength error."""
    counts = sorted({n for n, _ in runs})
    fig, axes = plt.subplots(len(counts), 2, figsize=(11, 3.6 * len(counts)), squeeze=False)
    for row, n in enumerate(counts):
        groups = {
            "shared": (runs.get((n, True), []), SHARED_COLOUR),
            "not shared": (runs.get((n, False), []), ALONE_COLOUR),
        }
        groups = {k: v for k, v in groups.items() if v[0]}
        k = len(next(iter(groups.values()))[0])
        plot_bands(
            axes[row, 0],
            groups,
            "distance_error",
            "distance error [m]",
            f"{k} runs, distance error, {n} robots",
        )
        plot_bands(
            axes[row, 1],
            groups,
            "strength_error",
            f"strength error [{units}]",
            f"{k} runs, strength error, {n} robots",
        )
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def field_of(record: Mapping[str, Any]):
    """Rebuild the run's field model from its record (devils and params)."""
    p = record["params"]
    devils = [
        DustDevil(
            d["x"],
            d["y"],
            d["strength"],
            vx=d["vx"],
            vy=d["vy"],
            height=d["height"],
            t_start=d["t_start"],
            lifetime=np.inf if d["lifetime"] is None else d["lifetime"],
        )
        for d in record["devils"]
    ]
    return make_field(p["field"], devils, cap=p["cap"])


def figure_single_run(
    record: Mapping[str, Any], path: Path, steps: Sequence[int] = (0, 50, 99)
) -> None:
    """Fig 3: field, robot tracks and predictions at the given steps of one run."""
    p = record["params"]
    field = field_of(record)
    w, h, cs = p["width"], p["height"], p["cell_size"]
    xs = (np.arange(w) + 0.5) * cs
    ys = (np.arange(h) + 0.5) * cs
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx, gy, np.zeros_like(gx)], axis=-1)
    steps = [s for s in steps if s < len(record["distance_error"])]
    fig, axes = plt.subplots(1, len(steps), figsize=(5.2 * len(steps), 5), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, step in zip(axes[0], steps, strict=True):
        t = (step + 1) * p["step_seconds"]
        e = np.abs(field.value(pts, t))
        im = ax.imshow(
            np.log10(np.maximum(e, 1e-3)),
            origin="lower",
            extent=(0, w * cs, 0, h * cs),
            cmap="viridis",
        )
        located = []
        for i, track in enumerate(record["tracks"]):
            tr = (np.array(track[: step + 2], float) + 0.5) * cs
            c = colours[i % len(colours)]
            ax.plot(tr[:, 0], tr[:, 1], "-", color=c, lw=1.2)
            ax.plot(tr[-1, 0], tr[-1, 1], "x", color="red", ms=9, mew=2)
            pred = record["predictions"][i][step]
            if pred is not None:
                ax.plot(pred[0], pred[1], "o", mfc="none", mec=c, ms=8, mew=1.5)
                located.append(pred[:2])
        if located:
            mx, my = np.mean(located, axis=0)
            ax.plot(mx, my, "P", color="white", mec="black", ms=11, label="mean prediction")
        for d in field.active_devils(t):
            dx, dy = d.position(t)
            ax.plot(dx, dy, "*", color="orange", mec="black", ms=16, label="dust devil")
        err = record["distance_error"][step]
        ax.set_title(
            f"step {step}: distance error " + ("n/a" if err is None else f"{err:.1f} m"),
            fontsize=10,
        )
        ax.set_xlim(0, w * cs)
        ax.set_ylim(0, h * cs)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(fontsize=7, loc="lower right")
        fig.colorbar(im, ax=ax, fraction=0.046, label="log10 |E| [V/m]")
    share = "shared" if p["share"] else "not shared"
    fig.suptitle(
        f"{p['estimator']}, {p['robots']} robots ({share}), {p['field']} field, "
        f"seed {record['seed']}: tracks (lines), robots (x), predictions (o)",
        fontsize=10,
    )
    fig.tight_layout()
    _save(fig, path)


def figure_panels(
    panels: Sequence[Mapping[str, Any]], path: Path, ncols: int = 2, suptitle: str = ""
) -> None:
    """A grid of band plots; each panel: dict(title, key, ylabel, groups, log=False)."""
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.6 * ncols, 3.7 * nrows), squeeze=False)
    for ax, panel in zip(axes.flat, panels, strict=False):
        plot_bands(
            ax,
            panel["groups"],
            panel["key"],
            panel["ylabel"],
            panel.get("title", ""),
            panel.get("log", False),
        )
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def figure_versus(
    x: Sequence[float],
    curves: Mapping[str, tuple[Sequence[np.ndarray], str]],
    path: Path,
    xlabel: str,
    ylabel: str,
    title: str = "",
    logx: bool = False,
    logy: bool = False,
    floor: float = 1e-3,
) -> None:
    """Median with IQR error bars of a scalar per run, against a swept parameter ``x``.

    ``curves`` maps label -> (one array of per-run values per x, colour). With ``logy`` values
    below ``floor`` are drawn at ``floor``; an x with no finite value is left out.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, (per_x, colour) in curves.items():
        q = np.full((len(per_x), 3), np.nan)
        for i, v in enumerate(per_x):
            v = np.asarray(v, float)
            if logy:
                v = np.where(np.isnan(v), np.nan, np.maximum(v, floor))
            if np.isfinite(v).any():
                q[i] = np.nanpercentile(v, [25, 50, 75])
        ax.errorbar(
            x,
            q[:, 1],
            yerr=[q[:, 1] - q[:, 0], q[:, 2] - q[:, 1]],
            color=colour,
            marker="o",
            capsize=3,
            label=label,
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if logx:
        ax.set_xscale("symlog", linthresh=0.1)
    if logy:
        ax.set_yscale("log")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def _save(fig: plt.Figure, path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
