"""Aggregate any sweep's results store into tables and figures (``marsbullet report DIR``).

Nothing here knows a particular run command: every numeric scalar of the run records is a metric,
every ``param.*`` column that takes more than one value is a swept parameter, and every numeric
list of the records is a time series.

* Tables, per command: for each combination of the swept parameters and each metric, the number
  of finished runs and the mean, std (ddof=1), median and quartiles (CSV, long format), plus a
  Markdown page with one table per metric and a run-status table.
* Figures (PNG, matplotlib Agg): each metric against a swept parameter — mean ± std on a line
  for a numeric parameter; every run as a point with its mean ± std beside it for a categorical
  one (``body``, ``strategy``: no line between categories) — and each series as the median over
  runs with an interquartile band, one line (or colour) per value of the ``hue`` parameter and
  one panel per combination of the remaining swept parameters.
* What to look at first: a metric with the same value in every run that records it gets no
  figure; it goes into one "same in every run" table. The metrics (and series) the study is
  about come first — those the sweep file names (``metrics = [...]``), else those its run
  command declares (``REPORT_METRICS`` in the command's module) — then the rest in record
  order, the run's cost (``elapsed_s``, ``timing.*``) last.

Only runs with status ``ok`` contribute to metrics and series; failures are counted. Parameters
are read, never guessed: the swept ones are the store's ``param.*`` columns (the validated
parameters of each run), and what a record echoes of its inputs — its ``params`` block (``inputs``
in records written before), its ``command`` and ``seed``, and any top-level field named like a
parameter — is neither a metric nor a series. Series of
different lengths (runs that finished early) are padded with their last value by default — a
finished run keeps its final state — or with NaN (``pad="nan"``) so that only runs still going
contribute.
"""

from __future__ import annotations

import math
import os
import re
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from marsbullet.core.errors import InputError
from marsbullet.core.paths import writable_dir
from marsbullet.sweep.store import PARAM_PREFIX, ResultStore, load_runs, load_summary

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Identity and bookkeeping columns that are never metrics (``elapsed_s`` is: run time matters).
NOT_METRICS = ("key", "command", "seed", "status", "error", "worker", "cpu_s")
#: Record blocks that echo the run's inputs (``inputs``: records written before ``params``), and
#: the record's own command and seed (stored as ``record.*``: the row's identity has those names).
ECHO_PREFIXES = ("params.", "inputs.")
ECHO_COLUMNS = ("record.command", "record.seed")


def is_echo(column: str, frame: pd.DataFrame) -> bool:
    """True for a record column that repeats an input rather than measuring something."""
    return (
        column.startswith(PARAM_PREFIX)
        or column.startswith(ECHO_PREFIXES)
        or column in ECHO_COLUMNS
        or PARAM_PREFIX + column in frame.columns
    )


MAX_PANELS = 30
PADS = ("last", "nan")


@dataclass
class CommandReport:
    """What the report found for one command (the HTML page lays itself out from it)."""

    swept: list[str]
    fixed: dict[str, Any]
    #: metrics and series in the order shown; the first ``len(first)`` are the study's own
    order: list[str]
    first: list[str]
    #: where ``first`` came from: "sweep file", "run command" or "" (nothing named)
    first_from: str
    constants: Path | None = None  # the "same in every run" table (CSV), if any metric is


@dataclass
class Report:
    out: Path
    files: list[Path] = field(default_factory=list)
    runs: int = 0
    commands: list[str] = field(default_factory=list)
    details: dict[str, CommandReport] = field(default_factory=dict)


def _label(name: str) -> str:
    return name[len(PARAM_PREFIX) :] if name.startswith(PARAM_PREFIX) else name


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "x"


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return f"{value:.4g}"
    return str(value)


def markdown_table(frame: pd.DataFrame) -> str:
    """A GitHub-flavoured Markdown table of ``frame`` (no index)."""
    cols = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(_fmt(v) for v in row) + " |")
    return "\n".join(lines) + "\n"


_WARNED: set[str] = set()


def _warn_once(line: str) -> None:
    if line not in _WARNED:  # once per report, not per command
        _WARNED.add(line)
        sys.stderr.write(f"warning: {line}\n")


def latest_sweep_file(root: Path, command: str) -> dict[str, Any] | None:
    """The latest sweep file of ``command`` run into the store (its copy in ``sweeps/``, parsed
    TOML); None if there is none or the copy cannot be read."""
    import tomllib

    skipped: list[str] = []
    entries = ResultStore(root).manifest(skipped)
    for line in dict.fromkeys(skipped):
        _warn_once(line)
    for entry in reversed(entries):
        sweep = entry.get("sweep", {})
        if entry.get("event") != "start" or sweep.get("command") != command:
            continue
        try:
            return tomllib.loads((root / sweep["copy"]).read_text(encoding="utf-8"))
        except (OSError, KeyError, ValueError):
            return None
    return None


def sweep_order(root: Path, command: str) -> list[str]:
    """Parameter names in the order the latest sweep file of ``command`` in the store gives them
    ([grid] first, then [[cases]], then [fixed]); empty if the copy cannot be read."""
    doc = latest_sweep_file(root, command)
    if doc is None:
        return []
    names: list[str] = list(doc.get("grid", {}))
    for case in doc.get("cases", []):
        names += list(case)
    names += list(doc.get("fixed", {}))
    return [PARAM_PREFIX + n for n in dict.fromkeys(names)]


def study_metrics(root: Path, command: str) -> tuple[list[str], str]:
    """The metrics the study is about and where that list came from: the latest sweep file's
    ``metrics``, else the run command's ``REPORT_METRICS``, else nothing."""
    doc = latest_sweep_file(root, command) or {}
    named = doc.get("metrics")
    if isinstance(named, list) and named:
        return [str(m) for m in named], "sweep file"
    try:
        from marsbullet.runs import get_command

        declared = getattr(get_command(command).module, "REPORT_METRICS", ())
    except (InputError, ImportError):  # a plug-in command not importable here: no defaults
        declared = ()
    return [str(m) for m in declared], ("run command" if declared else "")


#: The run's own cost: shown after what it measured.
COST_METRICS = ("elapsed_s",)
COST_PREFIXES = ("timing.",)


def order_metrics(names: list[str], first: list[str]) -> list[str]:
    """``names`` with those in ``first`` leading (in its order), the run's cost last."""
    lead = [m for m in first if m in names]
    cost = [m for m in names if m in COST_METRICS or m.startswith(COST_PREFIXES)]
    rest = [m for m in names if m not in lead and m not in cost]
    return lead + rest + [m for m in cost if m not in lead]


def constant_metrics(frame: pd.DataFrame, metrics: list[str]) -> pd.DataFrame:
    """Metrics with one value in every finished run that records them (at least two runs):
    metric, value, runs (how many record it, of how many finished)."""
    ok = frame[frame["status"] == "ok"]
    rows = []
    for metric in metrics:
        values = _numeric(ok[metric]).dropna()
        if len(values) > 1 and values.nunique() == 1:
            value = ok[metric].dropna().iloc[0]  # as recorded: a bool stays a bool
            if isinstance(value, float) and value.is_integer():
                value = int(value)  # a count in a column with gaps (NaN) is still a count
            runs = f"{len(values)}" if len(values) == len(ok) else f"{len(values)} of {len(ok)}"
            rows.append({"metric": metric, "value": value, "runs": runs})
    return pd.DataFrame(rows, columns=["metric", "value", "runs"])


def swept_parameters(
    frame: pd.DataFrame, order: list[str] | None = None
) -> tuple[list[str], dict[str, Any]]:
    """Parameter columns that vary and the constant ones with their value; swept ones follow
    ``order`` (e.g. the sweep file's), the rest after them in column order."""
    swept, fixed = [], {}
    rank = {name: i for i, name in enumerate(order or [])}
    columns = sorted(frame.columns, key=lambda c: rank.get(c, len(rank)))
    for col in columns:
        if col.startswith(PARAM_PREFIX):
            values = frame[col].dropna().unique()
            if len(values) > 1:
                swept.append(col)
            elif len(values) == 1:
                fixed[col] = values[0]
    return swept, fixed


def metric_columns(frame: pd.DataFrame) -> list[str]:
    """Numeric (or boolean) scalar columns of the records that are not an echo of the inputs."""
    ok = frame[frame["status"] == "ok"]
    metrics = []
    for col in frame.columns:
        if col in NOT_METRICS or is_echo(col, frame) or ok[col].isna().all():
            continue
        values = ok[col].dropna()
        if values.map(lambda v: isinstance(v, bool)).all():
            pass  # booleans are metrics too (mean = fraction true)
        elif not pd.api.types.is_numeric_dtype(values):
            continue
        metrics.append(col)
    return metrics


def _numeric(series: pd.Series) -> pd.Series:
    return pd.to_numeric(series.map(lambda v: float(v) if isinstance(v, bool) else v))


def aggregate(frame: pd.DataFrame, by: list[str], metrics: list[str]) -> pd.DataFrame:
    """Long table: ``by`` columns, metric, n, mean, std, median, q25, q75 (ok runs only)."""
    ok = frame[frame["status"] == "ok"]
    rows = []
    groups = ok.groupby(by, sort=True, dropna=False) if by else [((), ok)]
    for values, group in groups:
        values = values if isinstance(values, tuple) else (values,)
        for metric in metrics:
            x = _numeric(group[metric]).dropna().to_numpy(dtype=float)
            row = dict(zip([_label(b) for b in by], values, strict=True))
            row.update(
                metric=metric,
                n=len(x),
                mean=float(np.mean(x)) if len(x) else math.nan,
                std=float(np.std(x, ddof=1)) if len(x) > 1 else math.nan,
                median=float(np.median(x)) if len(x) else math.nan,
                q25=float(np.percentile(x, 25)) if len(x) else math.nan,
                q75=float(np.percentile(x, 75)) if len(x) else math.nan,
            )
            rows.append(row)
    return pd.DataFrame(rows)


def status_table(frame: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    if not by:  # nothing swept: one row of counts
        counts = frame["status"].value_counts().sort_index()
        return pd.DataFrame([counts.to_dict()], columns=list(counts.index))
    counts = frame.groupby([*by, "status"], dropna=False).size().unstack("status", fill_value=0)
    counts = counts.reset_index()
    counts.columns = [_label(str(c)) for c in counts.columns]
    return counts


def is_categorical(values: pd.Series) -> bool:
    """A parameter whose values are categories, not quantities: strings, lists, booleans."""
    return not pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values)


def _choose_x(frame: pd.DataFrame, swept: list[str], x: str | None) -> str | None:
    if x is not None:
        return x
    numeric = [s for s in swept if not is_categorical(frame[s])]
    pool = numeric or swept
    return max(pool, key=lambda s: frame[s].nunique()) if pool else None


def _resolve(name: str | None, swept: list[str], flag: str) -> str | None:
    if name is None:
        return None
    col = name if name.startswith(PARAM_PREFIX) else PARAM_PREFIX + name
    if col not in swept:
        names = ", ".join(_label(s) for s in swept) or "none"
        raise InputError(flag, f"{name!r} is not a swept parameter (swept: {names})")
    return col


def _panels(frame: pd.DataFrame, params: list[str]) -> list[tuple[dict[str, Any], pd.DataFrame]]:
    if not params:
        return [({}, frame)]
    out = []
    for values, group in frame.groupby(params, sort=True):
        values = values if isinstance(values, tuple) else (values,)
        out.append((dict(zip(params, values, strict=True)), group))
    return out[:MAX_PANELS]


def _title(values: dict[str, Any]) -> str:
    return ", ".join(f"{_label(k)}={_fmt(v)}" for k, v in values.items())


def _grid(n: int):
    import matplotlib.pyplot as plt

    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat)


def _category_label(value: Any) -> str:
    text = _fmt(value)
    return "none" if text == "[]" else text  # an empty list parameter (no faults): say so


def plot_metric(
    frame: pd.DataFrame, metric: str, x: str, hue: str | None, panels: list[str], path: Path
) -> Path:
    """:func:`metric_figure` written to ``path`` (PNG)."""
    import matplotlib.pyplot as plt

    fig = metric_figure(frame, metric, x, hue, panels)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def metric_figure(
    frame: pd.DataFrame, metric: str, x: str, hue: str | None, panels: list[str]
) -> Figure:
    """``metric`` against ``x``, a colour per ``hue`` value, a panel per the rest. A numeric
    ``x`` gets mean ± std on a line; a categorical one every run as a point and mean ± std
    beside them, the ``hue`` values side by side in each category (a line between categories
    would suggest an order and values in between that do not exist)."""
    ok = frame[frame["status"] == "ok"].copy()
    ok[metric] = _numeric(ok[metric])
    groups = _panels(ok, panels)
    fig, axes = _grid(len(groups))
    categorical = is_categorical(ok[x])
    ticks = sorted(ok[x].unique(), key=str) if categorical else sorted(ok[x].unique())
    hues = sorted(ok[hue].unique(), key=str) if hue else [None]
    for ax, (values, group) in zip(axes, groups, strict=False):
        for j, hv in enumerate(hues):
            sub = group[group[hue] == hv] if hue else group
            label = f"{_label(hue)}={_fmt(hv)}" if hue else None
            colour = f"C{j}"
            if sub[metric].isna().all():
                continue  # e.g. a physics-only figure: no grid entry in the legend
            if not categorical:
                stats = sub.groupby(x)[metric].agg(["mean", "std"]).reset_index()
                ax.errorbar(
                    stats[x], stats["mean"], yerr=stats["std"], marker="o", capsize=3,
                    label=label, color=colour,
                )  # fmt: skip
                continue
            # dodge: each hue value its own slot in the category, its runs spread across it
            slot = 0.8 / len(hues)
            for t, tick in enumerate(ticks):
                y = sub.loc[sub[x] == tick, metric].dropna().to_numpy(dtype=float)
                if not len(y):
                    continue
                centre = t - 0.4 + slot * (j + 0.5)
                spread = np.linspace(-0.2, 0.2, len(y)) * slot if len(y) > 1 else np.zeros(1)
                ax.plot(centre - 0.15 * slot + spread, y, "o", ms=4, alpha=0.5, color=colour)
                sd = float(np.std(y, ddof=1)) if len(y) > 1 else 0.0
                ax.errorbar(
                    centre + 0.25 * slot, float(np.mean(y)), yerr=sd, fmt="D", ms=5,
                    capsize=4, color=colour, label=label,
                )  # fmt: skip
                label = None  # one legend entry per hue value
        if categorical:
            names = [_category_label(t) for t in ticks]
            long = max(map(len, names), default=0) > 10
            ax.set_xticks(range(len(ticks)), names, rotation=20 if long else 0)
            ax.set_xlim(-0.6, len(ticks) - 0.4)
            ax.grid(alpha=0.3, axis="y")
        else:
            if len(ticks) <= 12:  # a few settings: tick each one, not 1.2, 1.4, ...
                ax.set_xticks(ticks)
            ax.grid(alpha=0.3)
        ax.set_title(_title(values), fontsize=9)
        ax.set_xlabel(_label(x))
    # categorical: say what the two marks are (the y label's second line)
    spread = "\n(dots: runs; ◆: mean ± std)" if categorical else " (mean ± std)"
    axes[0].set_ylabel(f"{metric}{spread}")
    if hue:
        axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def series_matrix(values: list[Any], pad: str) -> np.ndarray:
    """Runs × steps matrix of 1-D series, padded to the longest (see module docstring)."""
    arrays = [np.asarray(v, dtype=float) for v in values]
    n = max((len(a) for a in arrays), default=0)
    out = np.full((len(arrays), n), np.nan)
    for i, a in enumerate(arrays):
        out[i, : len(a)] = a
        if pad == "last" and len(a):
            out[i, len(a) :] = a[-1]
    return out


# Numeric lists that are sets, not series over time: the robots lost, the fault specs echoed.
NOT_SERIES = frozenset({"lost_robots", "stranded_robots", "faults"})


def series_columns(runs: pd.DataFrame) -> list[str]:
    """Columns holding a 1-D numeric list in every finished run that has them (echoes of a
    list-valued parameter, e.g. ``params.size``, excepted)."""
    out = []
    for col in runs.columns:
        if is_echo(col, runs) or col in NOT_SERIES:
            continue
        cells = [v for v in runs[col] if isinstance(v, (list, np.ndarray)) and len(v)]
        if not cells:
            continue
        try:
            ok = all(np.asarray(v, dtype=float).ndim == 1 for v in cells)
        except (TypeError, ValueError):
            ok = False
        if ok:
            out.append(col)
    return out


def plot_series(
    runs: pd.DataFrame, column: str, hue: str | None, panels: list[str], pad: str, path: Path
) -> Path | None:
    """Median over runs of a series with its interquartile band; None (no figure) when no run
    has a sample of it. A group whose runs all have empty series (e.g. one body of a mixed
    sweep) draws no line."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    groups = _panels(runs, panels)
    fig, axes = _grid(len(groups))
    drawn = 0
    for ax, (values, group) in zip(axes, groups, strict=False):
        for hv, sub in group.groupby(hue, sort=True) if hue else [(None, group)]:
            cells = [v for v in sub[column] if isinstance(v, (list, np.ndarray)) and len(v)]
            if not cells:
                continue
            drawn += 1
            m = series_matrix(cells, pad)
            with warnings.catch_warnings():  # all-NaN columns (pad="nan") are fine: gaps
                warnings.simplefilter("ignore", RuntimeWarning)
                q25, med, q75 = np.nanpercentile(m, [25, 50, 75], axis=0)
            t = np.arange(m.shape[1])
            label = f"{_label(hue)}={_fmt(hv)} (n={len(cells)})" if hue else f"n={len(cells)}"
            (line,) = ax.plot(t, med, label=label)
            ax.fill_between(t, q25, q75, alpha=0.25, color=line.get_color(), linewidth=0)
        ax.set_title(_title(values), fontsize=9)
        ax.set_xlabel("sample")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # samples are whole numbers
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    if not drawn:
        plt.close(fig)
        return None
    axes[0].set_ylabel(f"{column} (median, IQR)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def lost_rover_tables(commits: list[dict[str, Any]], by: list[str]) -> tuple[Any, Any] | None:
    """Rovers lost in physics runs (records with ``lost_rovers``): counts per configuration and
    cause, and per cause, manoeuvre and hazard level. None when no run records losses."""

    rows, runs = [], 0
    for commit in commits:
        record = commit.get("record") or {}
        if "lost_rovers" not in record:
            continue
        runs += 1
        config = {_label(k): _fmt(commit["params"].get(_label(k))) for k in by}
        for loss in record["lost_rovers"]:
            rows.append({**config, **{k: loss.get(k) for k in ("cause", "manoeuvre", "hazard")}})
    if not runs:
        return None
    if not rows:
        return pd.DataFrame({"runs": [runs], "rovers lost": [0]}), None
    frame = pd.DataFrame(rows)
    labels = [_label(k) for k in by]
    per_config = frame.groupby([*labels, "cause"]).size().rename("rovers").reset_index()
    detail = frame.groupby(["cause", "manoeuvre", "hazard"]).size().rename("rovers")
    return per_config, detail.reset_index()


def _write(path: Path, text: str, report: Report) -> None:
    path.write_text(text, encoding="utf-8")
    report.files.append(path)


def build_report(
    root: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    x: str | None = None,
    hue: str | None = None,
    pad: str = "last",
    figures: bool = True,
) -> Report:
    """Write tables and figures for the store at ``root`` into ``out`` (default ``root/report``)."""
    import matplotlib

    matplotlib.use("Agg")
    root = Path(root)
    if not root.is_dir():
        raise InputError(str(root), "results directory not found")
    if not (root / "runs").is_dir():
        raise InputError(str(root), "not a marsbullet results store (no runs/ folder)")
    if pad not in PADS:
        raise InputError("--pad", f"expected one of {', '.join(PADS)}")
    if out is not None and not str(out).strip():
        raise InputError("--out", "expected a folder name, got an empty string")
    summary = load_summary(root)
    if summary.empty:
        raise InputError(str(root), "the store holds no finished runs")
    report = Report(Path(out) if out else root / "report", runs=len(summary))
    writable_dir(report.out, "--out")
    superseded = summary.attrs.get("superseded", 0)
    damaged = len(ResultStore(root).keys()) - len(summary) - superseded

    index = [f"# Sweep report: {root}\n", f"{len(summary)} runs"]
    if superseded:
        index[-1] += f" ({superseded} older runs on since-changed input files left out)"
    if damaged:
        index[-1] += f" ({damaged} damaged run files skipped: re-run the sweep to recompute them)"
    index[-1] += ".\n"
    series_runs = load_runs(root) if figures else None
    commits = ResultStore(root).current_commits()[0]
    for command, frame in summary.groupby("command", sort=True):
        frame = frame.dropna(axis=1, how="all").reset_index(drop=True)
        report.commands.append(command)
        swept, fixed = swept_parameters(frame, sweep_order(root, command))
        hue_col = _resolve(hue, swept, "--hue")  # checked with --no-figures too
        x_col = _resolve(x, swept, "--x")
        metrics = metric_columns(frame)
        table = aggregate(frame, swept, metrics)
        name = _slug(command)
        csv_path = report.out / f"{name}_metrics.csv"
        table.to_csv(csv_path, index=False)
        report.files.append(csv_path)
        status = status_table(frame, swept)
        status.to_csv(report.out / f"{name}_status.csv", index=False)
        report.files.append(report.out / f"{name}_status.csv")
        constants = constant_metrics(frame, metrics)
        same = set(constants["metric"])
        assert series_runs is not None or not figures
        runs = (
            series_runs[(series_runs["command"] == command) & (series_runs["status"] == "ok")]
            if figures
            else None
        )
        series = series_columns(runs) if runs is not None else []
        first, first_from = study_metrics(root, command)
        known = set(metrics) | set(series)
        for missing in [m for m in first if m not in known and figures]:  # series read: figures
            _warn_once(
                f"{command}: the {first_from} names metric {missing!r}, which no run records"
            )
        order = order_metrics([m for m in metrics if m not in same] + series, first)
        lead = [m for m in first if m in order]
        detail = CommandReport(swept, fixed, order, lead, first_from if lead else "")
        report.details[command] = detail

        md = [f"# `{command}`: {len(frame)} runs\n"]
        md.append("Swept: " + (", ".join(f"`{_label(s)}`" for s in swept) or "nothing") + "\n")
        if fixed:
            md.append(
                "Fixed: " + ", ".join(f"`{_label(k)}`={_fmt(v)}" for k, v in fixed.items()) + "\n"
            )
        if lead:
            md.append(
                f"The study's metrics (from the {first_from}), shown first: "
                + ", ".join(f"`{m}`" for m in lead)
                + "\n"
            )
        md.append("## Run status\n\n" + markdown_table(status))
        lost = lost_rover_tables(
            [c for c in commits if c["command"] == command and c["status"] == "ok"], swept
        )
        if lost is not None:
            per_config, detail_table = lost
            md.append("## Lost rovers (physics runs)\n\n" + markdown_table(per_config))
            if detail_table is not None:
                md.append(
                    "By cause, manoeuvre and hazard level:\n\n" + markdown_table(detail_table)
                )
        if len(constants):
            path = report.out / f"{name}_constants.csv"
            constants.to_csv(path, index=False)
            report.files.append(path)
            detail.constants = path
            md.append(
                "## Same in every run\n\nMetrics with one value in every finished run that "
                "records them (no figure, no per-configuration table):\n\n"
                + markdown_table(constants)
            )
        by = [_label(s) for s in swept]
        for metric in (m for m in order if m in metrics):
            part = table[table["metric"] == metric][[*by, "n", "mean", "std", "median"]]
            md.append(f"## {metric}\n\n" + markdown_table(part))

        if figures:
            assert runs is not None
            x_col = x_col or _choose_x(frame, swept, None)
            figs: list[Path] = []
            rest = [s for s in swept if s != x_col]
            h_metric = hue_col if hue_col not in (None, x_col) else (rest[-1] if rest else None)
            panels_metric = [s for s in rest if s != h_metric]
            # Series: by default a line per value of the parameter with most values (ties: the
            # later one), e.g. robots for exploration, share for the anomaly study.
            h_series = hue_col or (
                max(reversed(swept), key=lambda s: frame[s].nunique()) if swept else None
            )
            panels_series = [s for s in swept if s != h_series]
            for item in order:  # the study's own first, the figures in the order shown
                if item in series:
                    path = report.out / f"{name}_{_slug(item)}_series.png"
                    drawn = plot_series(runs, item, h_series, panels_series, pad, path)
                    if drawn is not None:
                        figs.append(drawn)
                elif x_col is not None:
                    path = report.out / f"{name}_{_slug(item)}_vs_{_slug(_label(x_col))}.png"
                    figs.append(plot_metric(frame, item, x_col, h_metric, panels_metric, path))
            report.files.extend(figs)
            if figs:
                md.append("## Figures\n\n" + "".join(f"![{f.stem}]({f.name})\n\n" for f in figs))
        _write(report.out / f"{name}.md", "\n".join(md), report)
        index.append(f"- [`{command}`]({name}.md): {len(frame)} runs, {len(metrics)} metrics")
    _write(report.out / "index.md", "\n".join(index) + "\n", report)
    return report
