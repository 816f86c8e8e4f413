"""The learning example's table and figure, from output/results.csv and output/policy_seed*.json.

    python experiments/learning/report.py [--docs docs/learning.md]

Writes output/table.md and output/figure.png; ``--docs`` writes the table into the page's
generated block (a test checks the committed page against the committed CSV). "±" is the
half-width of a 95 % t-interval over seeds; differences are paired by seed (same map, same
body), and their p-values (paired t) are Holm-adjusted over the nine comparisons per metric.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))
import settings

ARMS = ("base station", "rendezvous", "trained", "random")
TRAINED = tuple(f"trained s{n}" for n in settings.TRAINING_SEEDS)  # one policy per CMA-ES seed
METRICS = (
    ("movement_per_cell", "moves per cell seen (per robot)"),
    ("data_at_risk", "data at risk"),
)


def ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % t-interval."""
    v = np.asarray(values, float)
    if v.size < 2:
        return float(v.mean()), float("nan")
    return float(v.mean()), float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size))


DOCS_WHO = "python experiments/learning/report.py --docs"


def _p(diffs: list[float]) -> float:
    """Two-sided paired t p of mean difference 0 (1 below 2 seeds or with no spread)."""
    d = np.asarray(diffs, float)
    if d.size < 2 or d.std(ddof=1) == 0:
        return 1.0
    return float(stats.ttest_1samp(d, 0.0).pvalue)


def _holm(p: list[float]) -> list[float]:
    order = np.argsort(p, kind="stable")
    out, running = [0.0] * len(p), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(p) - rank) * p[i]))
        out[i] = running
    return out


def _runs() -> tuple[dict[tuple[str, str], dict[int, dict]], list[str], dict]:
    rows = list(csv.DictReader((settings.OUT / "results.csv").open()))
    # "body" below is a (task, body) group: "20x20 grid", "12x12 grid", "12x12 physics"
    runs: dict[tuple[str, str], dict[int, dict]] = {}
    for r in rows:
        runs.setdefault((f"{r['task']} {r['body']}", r["arm"]), {})[int(r["seed"])] = r
    groups = ("20x20 grid", "12x12 grid", "12x12 physics")
    bodies = [b for b in groups if any(k[0] == b for k in runs)]
    # "trained": on each map, the mean of the training seeds' policies (the training
    # procedure's result, not one lucky run of it)
    for body in bodies:
        per = [runs.get((body, arm), {}) for arm in TRAINED]
        seeds = sorted(set.intersection(*(set(p) for p in per))) if all(per) else []
        runs[(body, "trained")] = {
            s: {
                "completed": str(all(p[s]["completed"] == "True" for p in per)),
                **{
                    key: float(np.mean([float(p[s][key]) for p in per]))
                    for key in ("movement_per_cell", "data_at_risk", "exchanges")
                },
            }
            for s in seeds
        }
    policies = {
        n: json.loads(settings.policy_file(n).read_text())
        for n in settings.TRAINING_SEEDS
        if settings.policy_file(n).exists()
    }
    return runs, bodies, policies


def table() -> str:
    """The page's tables, from output/results.csv and output/policy_seed<N>.json."""
    runs, bodies, policies = _runs()
    lines = [
        "Per arm, mean ± 95 % half-width over seeds (exchanges: mean); `trained s<N>`: the policy "
        "of CMA-ES seed N, `trained`: on each map the mean of those policies:",
        "",
        "| maps, body | arm | runs | completed | moves per cell seen | data at risk | exchanges |",
        "|---|---|---|---|---|---|---|",
    ]
    for body in bodies:
        for arm in (*ARMS[:2], *TRAINED, *ARMS[2:]):
            got = runs.get((body, arm))
            if not got:
                continue
            vals = list(got.values())
            cells = [f"| {body} | {arm} | {len(vals)} |"]
            cells.append(f" {sum(v['completed'] == 'True' for v in vals)}/{len(vals)} |")
            for key, _ in METRICS:
                m, h = ci([float(v[key]) for v in vals])
                cells.append(
                    f" {m:.3f} ± {h:.3f} |"
                    if key == "movement_per_cell"
                    else f" {m:.1f} ± {h:.1f} |"
                )
            m, _ = ci([float(v["exchanges"]) for v in vals])
            cells.append(f" {m:.1f} |")
            lines.append("".join(cells))
    lines.append("")
    lines.append(
        "Paired differences (same seed and body; `trained`: the mean of the training seeds' "
        "policies), mean ± 95 % half-width; p: paired t, Holm-adjusted over the nine "
        "comparisons (per metric):"
    )
    lines.append("")
    lines.append(
        "| maps, body | comparison | moves per cell seen | p (Holm) | data at risk | p (Holm) "
        "| seeds |"
    )
    lines.append("|---|---|---|---|---|---|---|")
    cells_of, ps = [], {key: [] for key, _ in METRICS}
    for body in bodies:
        for a, b in (("trained", "random"), ("trained", "rendezvous"), ("trained", "base station")):
            ra, rb = runs.get((body, a), {}), runs.get((body, b), {})
            seeds = sorted(set(ra) & set(rb))
            if not seeds:
                continue
            means = []
            for key, _ in METRICS:
                d = [float(ra[s][key]) - float(rb[s][key]) for s in seeds]
                means.append(ci(d))
                ps[key].append(_p(d))
            cells_of.append((body, a, b, means, len(seeds)))
    adjusted = {key: _holm(v) for key, v in ps.items()}
    for i, (body, a, b, means, n) in enumerate(cells_of):
        (mm, mh), (dm, dh) = means
        lines.append(
            f"| {body} | {a} − {b} | {mm:+.3f} ± {mh:.3f} | {adjusted['movement_per_cell'][i]:.3g} "
            f"| {dm:+.1f} ± {dh:.1f} | {adjusted['data_at_risk'][i]:.3g} | {n} |"
        )
    lines += ["", *replication(runs, bodies)]
    if "12x12 physics" in bodies:
        lines.append("")
        lines.append(
            "12x12 maps, physics vs grid, same seeds (physics − grid), mean ± 95 % half-width:"
        )
        lines.append("")
        lines.append("| arm | moves per cell seen | data at risk | seeds |")
        lines.append("|---|---|---|---|")
        for arm in ARMS:
            rp, rg = runs.get(("12x12 physics", arm), {}), runs.get(("12x12 grid", arm), {})
            seeds = sorted(set(rp) & set(rg))
            if not seeds:
                continue
            cells = [f"| {arm} |"]
            for key, _ in METRICS:
                m, h = ci([float(rp[s][key]) - float(rg[s][key]) for s in seeds])
                cells.append(
                    f" {m:+.3f} ± {h:.3f} |"
                    if key == "movement_per_cell"
                    else f" {m:+.1f} ± {h:.1f} |"
                )
            cells.append(f" {len(seeds)} |")
            lines.append("".join(cells))
    lines.append("")
    for n, policy in policies.items():
        lines.append(
            f"Training, CMA-ES seed {n}: {policy['generations']} generations × "
            f"{policy['popsize']}, {policy['evaluations']} candidate evaluations on "
            f"{len(policy['train_seeds'])} maps, {policy['wall_s'] / 60:.1f} min wall "
            f"({policy['cpu_s'] / 60:.1f} CPU-min) with {policy['workers']} workers; return "
            f"{policy['start_return']:.1f} (start: the nearest-frontier brain) → "
            f"{policy['train_return']:.1f}."
        )
        lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"


def replication(runs: dict[tuple[str, str], dict[int, dict]], bodies: list[str]) -> list[str]:
    """Does each training seed's policy say the same? Per comparison, the mean paired
    difference of every training seed's policy (descriptive: the inference is the table
    above), and in how many the sign agrees with the pooled policy's."""
    head = " / ".join(f"s{n}" for n in settings.TRAINING_SEEDS)
    lines = [
        f"Replication over training seeds: each policy's mean paired difference ({head}) and "
        "the seeds whose sign is the pooled policy's:",
        "",
        "| maps, body | comparison | moves per cell seen | same sign | data at risk | same sign |",
        "|---|---|---|---|---|---|",
    ]
    for body in bodies:
        for b in ("random", "rendezvous", "base station"):
            rb = runs.get((body, b), {})
            cells = [f"| {body} | trained − {b} |"]
            for key, _ in METRICS:
                pooled = [
                    float(v[key]) - float(rb[s][key])
                    for s, v in runs[(body, "trained")].items()
                    if s in rb
                ]
                means = []
                for arm in TRAINED:
                    ra = runs.get((body, arm), {})
                    d = [float(ra[s][key]) - float(rb[s][key]) for s in sorted(set(ra) & set(rb))]
                    means.append(float(np.mean(d)) if d else float("nan"))
                spelt = " / ".join(
                    f"{m:+.3f}" if key == "movement_per_cell" else f"{m:+.1f}" for m in means
                )
                sign = np.sign(np.mean(pooled)) if pooled else 0.0
                agree = sum(np.sign(m) == sign for m in means if not np.isnan(m))
                cells.append(f" {spelt} | {agree} of {len(means)} |")
            lines.append("".join(cells))
    return lines


def main(argv: list[str] | None = None) -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--docs", default=None, help="page with the table's generated block")
    args = ap.parse_args(argv)
    text = table()
    (settings.OUT / "table.md").write_text(text)
    print(text, end="")
    if args.docs:
        from marsbullet.core.docblocks import write_block

        write_block(args.docs, DOCS_WHO, text)
    runs, bodies, _ = _runs()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    width = 0.8 / max(1, len(bodies))
    for ax, (key, label) in zip(axes, METRICS, strict=True):
        for j, body in enumerate(bodies):
            means, errs, xs = [], [], []
            for i, arm in enumerate(ARMS):
                got = runs.get((body, arm))
                if not got:
                    continue
                m, h = ci([float(v[key]) for v in got.values()])
                means.append(m)
                errs.append(0 if np.isnan(h) else h)
                xs.append(i + (j - (len(bodies) - 1) / 2) * width)
            ax.bar(xs, means, width, yerr=errs, capsize=3, label=f"{body} body")
        ax.set_xticks(range(len(ARMS)), ARMS)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    fig.suptitle(
        f"Exploration, {settings.ENV['robots']} rovers on generated maps: the policy trained on "
        f"the grid (the mean of {len(TRAINED)} training seeds' policies) vs the brain's protocols\n"
        "and a random policy (95 % intervals over seeds)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(settings.OUT / "figure.png", dpi=110)


if __name__ == "__main__":
    main()
