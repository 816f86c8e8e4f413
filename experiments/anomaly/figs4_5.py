"""Reproduce the paper's Figs 3–5 (dust-devil characterisation).

    python -m experiments.anomaly.figs4_5 --out results/anomaly/figs4_5

20 runs (seeds 0–19) × {2, 5} robots × {shared, not shared} with ``extended_gradients`` on the
paper field (S = 25 kV·m, line factor 5: the documented default regime). Writes

* ``figs4_5.png`` — distance and strength error over 100 steps, median and IQR bands;
* ``figs4_5.csv`` — the bands (group, metric, step, median, q25, q75, n);
* ``runs.csv`` — one row per run (final errors, devil position);
* ``fig3_single_run.png`` — field, tracks and predictions at steps 0, 50, 99 (2 robots, shared);
* ``summary.json`` — medians at a few steps per group, and the parameters used.

``--set KEY=JSON`` changes a parameter for every run (e.g. ``--set strength=25`` for the other
regime, where every noise-free line ends on the source).
"""

from __future__ import annotations

from experiments.anomaly.common import base_parser, log, overrides
from marsbullet.studies.anomaly import reproduce_figs


def main(argv: list[str] | None = None) -> int:
    parser = base_parser(__doc__.splitlines()[1], "results/anomaly/figs4_5")
    parser.add_argument("--single-seed", type=int, default=0, help="seed of the Fig 3 run")
    args = parser.parse_args(argv)
    seeds = range(args.first_seed, args.first_seed + args.runs)
    files = reproduce_figs(args.out, seeds, args.workers, overrides(args.set), args.single_seed)
    log(f"wrote {args.out}/: " + ", ".join(files))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
