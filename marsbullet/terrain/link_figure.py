"""Link margin over the canonical rugged map from one antenna, drawn, and the shares it quotes.

    python -m marsbullet.terrain.link_figure [--out docs/img/link_margin.png] [--cell-size 2]

The antenna is the base station's mast (1.0 m) at the map centre; the other end is a rover's
antenna (0.5 m) on every cell, over the heights the physics body drives on. Panels: the hazard
map; ``ray`` (clear or blocked); the margin of the ``uhf`` request link and of the ``wifi`` data
link (median: without shadowing, which adds sigma = 4 dB per cell pair in a run). The protocol's
ranges (the data link's 2 cells) are left out: this is the radio alone. Prints the numbers
docs/radio.md quotes.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from marsbullet.core.seeding import Streams
from marsbullet.terrain.heightfield import EXPLORATION_CELL, HeightfieldConfig
from marsbullet.terrain.link import LONG, SHORT, LinkModel, Preset, preset, radio_heightfield
from marsbullet.terrain.maps import TerrainMap, load_map


def median_preset(name: str) -> Preset:
    """The preset without shadowing: the margin a pair has on average."""
    p = preset(name)
    return replace(p, short=replace(p.short, sigma=0.0), long=replace(p.long, sigma=0.0))


def from_antenna(model: LinkModel, terrain: TerrainMap, radio: int) -> dict[str, np.ndarray]:
    """Per cell: clear, up, margin, diffraction of ``radio`` from the base mast at the centre."""
    h, w = terrain.shape
    sx, sy = terrain.start_cell()
    base = model.endpoint(sy * w + sx, base=True)
    out = {k: np.zeros((h, w)) for k in ("clear", "up", "margin", "diffraction")}
    for c in range(h * w):
        b = model.budget(radio, base, model.endpoint(c))
        y, x = divmod(c, w)
        out["clear"][y, x] = b.clear
        out["up"][y, x] = b.up
        out["margin"][y, x] = b.margin
        out["diffraction"][y, x] = b.diffraction
    return out


def compute(terrain: TerrainMap, cell_size: float, seed: int = 0) -> dict[str, dict]:
    heights = radio_heightfield(terrain, HeightfieldConfig(cell_size=cell_size))
    out = {"ray": from_antenna(LinkModel(heights, preset("ray"), Streams(seed)), terrain, LONG)}
    for name in ("uhf", "wifi"):
        median = LinkModel(heights, median_preset(name), Streams(seed))
        shadowed = LinkModel(heights, preset(name), Streams(seed))
        for radio, label in ((LONG, "long"), (SHORT, "short")):
            got = from_antenna(median, terrain, radio)
            got["up_shadowed"] = from_antenna(shadowed, terrain, radio)["up"]
            out[f"{name}_{label}"] = got
    return out


def report(terrain: TerrainMap, maps: dict[str, dict]) -> str:
    passable = terrain.passable
    lines = [f"cells in line of sight of the base mast (ray): {maps['ray']['clear'].mean():.1%}"]
    for key, got in maps.items():
        if key == "ray":
            continue
        blocked = got["clear"] == 0
        lines.append(
            f"{key}: up {got['up'].mean():.1%} (with shadowing, seed 0: "
            f"{got['up_shadowed'].mean():.1%}; passable cells {got['up'][passable].mean():.1%}), "
            f"margin min {got['margin'].min():.1f} / median {np.median(got['margin']):.1f} dB, "
            f"diffraction where the ray is blocked: median "
            f"{np.median(got['diffraction'][blocked]):.1f}, 90 % "
            f"{np.quantile(got['diffraction'][blocked], 0.9):.1f} dB"
        )
    return "\n".join(lines)


def draw(terrain: TerrainMap, maps: dict[str, dict], cell_size: float, out: str | Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap, TwoSlopeNorm

    from marsbullet.terrain.canonical import HAZARD_BGR

    h, w = terrain.shape
    box = (0.0, w * cell_size, 0.0, h * cell_size)
    sx, sy = terrain.start_cell()
    mast = ((sx + 0.5) * cell_size, (sy + 0.5) * cell_size)
    fig, axes = plt.subplots(1, 4, figsize=(20, 5.6), constrained_layout=True)
    rgb = HAZARD_BGR[:, ::-1] / 255.0
    axes[0].imshow(rgb[terrain.hazard], origin="lower", extent=box, interpolation="nearest")
    axes[0].set_title("hazard level\n(dark red: 5, boulder blocks 0.8-1.0 m high)")
    axes[1].imshow(
        maps["ray"]["clear"],
        origin="lower",
        extent=box,
        cmap=ListedColormap(["#444444", "#f2f2f2"]),
        interpolation="nearest",
    )
    axes[1].set_title(f"ray: line of sight (light)\n{maps['ray']['clear'].mean():.0%} of cells")
    for ax, key, title in (
        (axes[2], "uhf_long", "uhf request link (401 MHz, 5 W, 8 kbit/s)"),
        (axes[3], "wifi_short", "wifi data link (2.4 GHz, 0.1 W, 6 Mbit/s)"),
    ):
        margin = maps[key]["margin"]
        # the mast's own cell is ~120 dB: cap the scale so the terrain's few dB show
        norm = TwoSlopeNorm(vmin=min(-20.0, margin.min()), vcenter=0.0, vmax=80.0)
        im = ax.imshow(margin, origin="lower", extent=box, cmap="RdYlBu", norm=norm)
        ax.contour(margin, levels=[0.0], colors="k", linewidths=0.8, origin="lower", extent=box)
        ax.set_title(f"{title}\nmargin, up on {maps[key]['up'].mean():.0%} of cells")
        fig.colorbar(im, ax=ax, shrink=0.85, extend="max", label="margin [dB] (black line: 0)")
    for ax in axes:
        ax.plot(*mast, marker="^", color="magenta", markersize=9, markeredgecolor="k")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.suptitle(
        f"Links from the base mast (1.0 m, magenta) to a rover antenna (0.5 m) on every cell of "
        f"the {terrain.name} map at {cell_size:g} m cells; margins without shadowing "
        f"(a run adds sigma = 4 dB per cell pair)"
    )
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/link_margin.png"))
    parser.add_argument("--map", default="rugged")
    parser.add_argument("--cell-size", type=float, default=EXPLORATION_CELL)
    args = parser.parse_args(argv)
    terrain = load_map(args.map)
    maps = compute(terrain, args.cell_size)
    print(report(terrain, maps))
    draw(terrain, maps, args.cell_size, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
