"""Does a meeting point need choosing for the link? The short link between cells 1 and 2 apart.

    python experiments/radio/meeting_links.py [--pairs 3000] [--out FILE.json]

Rendezvous partners end their routes on the meeting cell and its neighbour (physics) or on one
cell (grid); the short (data) link is checked there. On the canonical rugged map at the
exploration cell size, for each preset with a link model (``ray``, ``uhf``, ``wifi``), the
share of drivable cell pairs 1 and 2 cells apart (along x and y, from random cells) whose short
link the model has up, and its margin. Writes ``reference/meeting_links.json`` (docs/radio.md,
"Meeting points").
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from marsbullet.core.seeding import Streams
from marsbullet.terrain.heightfield import HeightfieldConfig
from marsbullet.terrain.link import SHORT, link_model, radio_heightfield
from marsbullet.terrain.maps import load_map

OUT = Path(__file__).parent / "reference" / "meeting_links.json"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3000, help="random start cells")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    terrain = load_map("rugged")
    heights = radio_heightfield(terrain, HeightfieldConfig.exploration())
    h, w = terrain.shape
    ok = terrain.passable
    rng = np.random.default_rng(0)
    starts = [int(c) for c in rng.choice(h * w, args.pairs, replace=False) if ok.reshape(-1)[c]]
    out: dict = {"map": terrain.name, "cell_size_m": heights.frame.cell_size, "presets": {}}
    for name in ("ray", "uhf", "wifi"):
        model = link_model(heights, name, Streams(0))
        rows = {}
        for gap in (1, 2):
            ups, margins = [], []
            for c in starts:
                x, y = c % w, c // w
                for dx, dy in ((gap, 0), (0, gap)):
                    if x + dx < w and y + dy < h and ok[y + dy, x + dx]:
                        b = model.budget(SHORT, model.endpoint(c), model.endpoint(c + dy * w + dx))
                        ups.append(b.up)
                        margins.append(b.margin)
            rows[f"{gap}_cells"] = {
                "pairs": len(ups),
                "up_share": round(float(np.mean(ups)), 4),
                "min_margin_db": round(float(np.min(margins)), 1),
                "p1_margin_db": round(float(np.percentile(margins, 1)), 1),
            }
        out["presets"][name] = rows
        print(name, rows)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out} ({out['wall_s']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
