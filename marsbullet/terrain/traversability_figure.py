"""The traversability map of the canonical rugged map, drawn, and its per-level keep-out shares.

    python -m marsbullet.terrain.traversability_figure [--out docs/img/traversability.png]
                                                       [--docs docs/physics.md]

Panels: the hazard levels, then slope, step and roughness per height vertex (each colour bar
marks its limit where it has one), the keep-out map (cells for the brain, vertices for the
supervisor's fine checks) and the share of each level's cells each limit keeps out. Prints the
numbers docs/physics.md quotes ("Traversability map"); ``--docs`` writes its share table there
(a generated block; a test checks the committed page against the map).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from marsbullet.core.docblocks import read_page, write_block
from marsbullet.core.errors import InputError
from marsbullet.terrain.heightfield import HeightfieldConfig
from marsbullet.terrain.maps import TerrainMap, load_map
from marsbullet.terrain.traversability import LATERAL_ROOM, TraversabilityMap

LEVELS = (1, 2, 3, 4, 5)


def shares(m: TraversabilityMap) -> dict[str, dict[int, float]]:
    """Per check (and all together), the share of each hazard level's cells over its limit."""
    lim = m.limits
    checks = {
        "slope": m.cell_slope > lim.slope,
        "step": m.cell_step > lim.step,
        "belly": m.cell_belly > lim.belly,
        "squeezed": m.squeezed,
        "keep-out": m.keep_out,
    }
    return {
        name: {lv: float(flag[m.hazard == lv].mean()) for lv in LEVELS if (m.hazard == lv).any()}
        for name, flag in checks.items()
    }


DOCS_WHO = "python -m marsbullet.terrain.traversability_figure --docs"


def shares_markdown(terrain: TerrainMap, model, hf: HeightfieldConfig) -> str:
    """The share table of docs/physics.md: per check, the share of each level's cells kept
    out, at the planner's margin, and the keep-out row at margin 1."""
    m = TraversabilityMap.from_terrain(terrain, hf, model)
    full = TraversabilityMap.from_terrain(terrain, hf, model, margin=1.0)
    lim, lim1 = m.limits, full.limits
    label = {
        "slope": f"slope > {math.degrees(lim.slope):.1f}°",
        "step": f"step > {lim.step:.3f} m",
        "belly": f"belly > {lim.belly:.3f} m",
        "squeezed": f"squeezed (keep-out ground within {LATERAL_ROOM:g} m on both sides)",
        "keep-out": "**keep-out**",
    }
    by = shares(m)

    def pct(v: float, bold: bool = False) -> str:
        text = "0 %" if v == 0 else f"{100 * v:.1f} %"
        return f"**{text}**" if bold else text

    rows = ["| check | " + " | ".join(f"level {lv}" for lv in LEVELS) + " |"]
    rows.append("|---" * (len(LEVELS) + 1) + "|")
    for name, text in label.items():
        bold = name == "keep-out"
        cells = [pct(by[name].get(lv, 0.0), bold) for lv in LEVELS]
        if bold:
            cells[-1] += " (rule)"
        rows.append(f"| {text} | " + " | ".join(cells) + " |")
    one = shares(full)["keep-out"]
    rows.append(
        f"| keep-out at margin 1 (limits {math.degrees(lim1.slope):.1f}°, {lim1.step:.3f} m, "
        f"{lim1.belly:.3f} m) | " + " | ".join(pct(one.get(lv, 0.0)) for lv in LEVELS) + " |"
    )
    return "\n".join(rows)


def ride_tilt(m: TraversabilityMap, q: float = 0.9) -> dict[int, float]:
    """Per level, the ``q`` quantile of atan(cell step / spacing) [deg]: the tilt a residual
    rise spread over one vertex spacing gives (compare the trials' peak chassis tilt)."""
    tilt = np.degrees(np.arctan(m.cell_step / m.spacing))
    return {lv: float(np.quantile(tilt[m.hazard == lv], q)) for lv in LEVELS[:4]}


def report(terrain: TerrainMap, model, hf: HeightfieldConfig) -> str:
    lines = []
    for margin in (2.0 / 3.0, 1.0):
        m = TraversabilityMap.from_terrain(terrain, hf, model, margin=margin)
        lim = m.limits
        lines.append(
            f"margin {margin:.2f}: slope {math.degrees(lim.slope):.1f} deg, step {lim.step:.3f} m,"
            f" belly {lim.belly:.3f} m (static stability {math.degrees(lim.static_stability):.1f}"
            f" deg, clearance {lim.clearance:.3f} m, patch {2 * m.patch + 1}x{2 * m.patch + 1})"
        )
        for name, by_level in shares(m).items():
            cells = ", ".join(f"L{lv} {100 * s:5.1f} %" for lv, s in by_level.items())
            lines.append(f"  {name:>8}: {cells}")
    tilt = ride_tilt(TraversabilityMap.from_terrain(terrain, hf, model))
    lines.append(
        "ride tilt atan(step / spacing), 90th percentile per level: "
        + ", ".join(f"L{lv} {t:.1f} deg" for lv, t in tilt.items())
    )
    return "\n".join(lines)


def draw(m: TraversabilityMap, out: str | Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap

    from marsbullet.terrain.canonical import HAZARD_BGR

    ex, ey = m.frame.extent
    box = (0.0, ex, 0.0, ey)
    fig, axes = plt.subplots(2, 3, figsize=(15, 9.6), constrained_layout=True)
    rgb = HAZARD_BGR[1:, ::-1] / 255.0
    ax = axes[0, 0]
    im = ax.imshow(
        m.hazard, origin="lower", extent=box, cmap=ListedColormap(rgb),
        norm=BoundaryNorm(np.arange(0.5, 6.0), 5), interpolation="nearest",
    )  # fmt: skip
    fig.colorbar(im, ax=ax, ticks=LEVELS, shrink=0.85, label="hazard level")
    ax.set_title(f"hazard levels ({m.frame.cell_size:g} m cells)")
    lim = m.limits
    panels = [
        (axes[0, 1], np.degrees(m.slope), "slope [deg] (plane fit)", 25.0, math.degrees(lim.slope)),
        (axes[0, 2], m.step, "step [m] (residual max - min)", 0.3, lim.step),
        (axes[1, 0], m.roughness, "roughness [m] (residual s.d.)", 0.08, None),
    ]
    k = m.slope.shape[0] // m.frame.height
    # level-5 ground in grey: the scales show the ground a rover may drive on (and the walls'
    # foot, where a footprint outside a block reaches up it)
    block = np.kron(m.hazard >= 5, np.ones((k, k), dtype=bool))
    cmap = matplotlib.colormaps["magma"].with_extremes(bad="#9a9a9a")
    for ax, data, title, top, limit in panels:
        shown = np.ma.masked_array(data, mask=block)
        im = ax.imshow(shown, origin="lower", extent=box, cmap=cmap, vmin=0.0, vmax=top)
        bar = fig.colorbar(im, ax=ax, shrink=0.85)
        if limit is not None:
            bar.ax.axhline(limit, color="cyan", lw=2.5)
            title += f"; limit {limit:.3g} (cyan)"
        ax.set_title(title)
    ax = axes[1, 1]
    # 0 free, 1 keep-out for the supervisor only (fine map), 2 keep-out cell (both)
    cells = np.kron(m.keep_out, np.ones((k, k), dtype=bool))
    show = np.where(cells, 2, np.where(m.vertex_keep_out, 1, 0))
    ax.imshow(
        show, origin="lower", extent=box, interpolation="nearest",
        cmap=ListedColormap(["#e8e8e0", "#f0a030", "#b01818"]), vmin=-0.5, vmax=2.5,
    )  # fmt: skip
    ax.set_title("keep-out: cells (red), fine map only (orange)")
    for ax in (*axes[0], axes[1, 0], axes[1, 1]):
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    ax = axes[1, 2]
    by = shares(m)
    width = 0.16
    colours = {
        "slope": "#4878d0",
        "step": "#ee854a",
        "belly": "#6acc64",
        "squeezed": "#9467bd",
        "keep-out": "#b01818",
    }
    for i, (name, colour) in enumerate(colours.items()):
        lv = list(by[name])
        x = np.array(lv) + (i - 2) * width
        ax.bar(x, [100 * by[name][v] for v in lv], width, label=name, color=colour)
        if name == "keep-out":
            for xv, v in zip(x, lv, strict=True):
                ax.text(xv, 100 * by[name][v] + 1.5, f"{100 * by[name][v]:.1f}", ha="center")
    ax.set_xticks(LEVELS)
    ax.set_xlabel("hazard level")
    ax.set_ylabel("cells kept out [%]")
    ax.set_ylim(0, 105)
    ax.legend(loc="upper left")
    ax.set_title("share of each level's cells over each limit (level 5: all, by rule)")
    fig.suptitle(
        f"Traversability of the canonical rugged map ({m.frame.width} x {m.frame.height} cells"
        f" of {m.frame.cell_size:g} m, vertices every {m.spacing:g} m, footprint patch"
        f" {2 * m.patch + 1} x {2 * m.patch + 1}), shipped rover, margin {lim.margin:.2f}",
        fontsize=13,
    )
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    try:
        _main(argv)
    except InputError as exc:  # a bad --docs page: the message names the flag
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def _main(argv: list[str] | None) -> None:
    from marsbullet.core.assets import asset_path
    from marsbullet.terrain.rover import read_rover_urdf

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/traversability.png"))
    parser.add_argument("--docs", type=Path, default=None, help="page with the share table")
    args = parser.parse_args(argv)
    if args.docs is not None:
        read_page(args.docs, DOCS_WHO)  # fail before the work
    terrain, hf = load_map("rugged"), HeightfieldConfig.exploration()
    model = read_rover_urdf(asset_path("urdf", "rover.urdf"))
    print(report(terrain, model, hf))
    if args.docs is not None:
        write_block(args.docs, DOCS_WHO, shares_markdown(terrain, model, hf))
        print(f"{args.docs}: share table written")
    draw(TraversabilityMap.from_terrain(terrain, hf, model), args.out)
    print(f"{args.out}: written")


if __name__ == "__main__":
    sys.exit(main())
