"""The grid body's radio at the paper's scale (100 m cells): heights sampled as finely as fit,
and a link budget that binds."""

from marsbullet.missions.exploration import Params, radio_heights, run
from marsbullet.terrain.heightfield import BLOCK_HEIGHT, MAX_VERTICES, HeightfieldConfig


def test_the_radio_heights_fit_at_100_m_cells_and_keep_steep_walls():
    grid = Params(map="rugged", radio="uhf", cell_size=100.0)
    cfg = radio_heights(grid, (100, 100))
    assert cfg.subcells == 20 and cfg.spacing == 5.0  # 2,000 x 2,000 samples
    assert (100 * cfg.subcells) ** 2 <= MAX_VERTICES
    assert cfg.block_height >= cfg.spacing  # level-5 walls stay >= 45 deg
    # where the physics body's heights fit, the radio sees exactly them
    small = Params(map="rugged", radio="uhf", cell_size=2.0)
    assert radio_heights(small, (100, 100)) == HeightfieldConfig(cell_size=2.0)
    assert HeightfieldConfig(cell_size=2.0).block_height == BLOCK_HEIGHT
    # the physics body drives on its heights: never coarsened
    phys = Params(map="rugged", body="physics", radio="uhf", cell_size=100.0)
    assert radio_heights(phys, (100, 100)) == HeightfieldConfig(cell_size=100.0)


def test_a_wifi_link_at_the_papers_scale_turns_requests_down():
    kw = dict(map="random", size=(24, 24), strategy="rendezvous", robots=3, connection_time=60)
    paper = run(Params(**kw), 1)
    wifi = run(Params(**kw, radio="wifi", cell_size=100.0), 1)
    assert paper["completed"] and wifi["completed"]
    # a 2.4 GHz link of a few hundred metres on a 2.4 km site: requests go unheard
    assert wifi["requests"] > paper["requests"] and wifi["exchanges"] < paper["exchanges"]
