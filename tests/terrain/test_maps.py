import numpy as np
import pytest

from marsbullet.brain.gridgraph import GridGraph
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams
from marsbullet.terrain.canonical import canonical_maps
from marsbullet.terrain.maps import generate_rugged, load_map


def _accessible_share(t):
    sx, sy = t.start_cell()
    return GridGraph(t.passable).reachable(sy * t.shape[1] + sx).mean()


def test_shipped_maps_equal_generator_output():
    for name, expected in canonical_maps().items():
        shipped = load_map(name)
        assert np.array_equal(shipped.hazard, expected.hazard), name


def test_canonical_rugged_accessible_share_matches_paper():
    assert 0.83 <= _accessible_share(load_map("rugged")) <= 0.85
    assert _accessible_share(load_map("flat")) == 1.0


def test_generator_any_size_and_levels():
    t = generate_rugged(Streams(1), width=37, height=21)
    assert t.shape == (21, 37)
    assert set(np.unique(t.hazard)) <= {1, 2, 3, 4, 5}
    assert t.hazard[10, 18] == 1  # landing site cleared


def test_different_seed_different_map():
    assert not np.array_equal(
        generate_rugged(Streams(1)).hazard, generate_rugged(Streams(2)).hazard
    )


def test_load_user_maps(tmp_path):
    import cv2

    hazard = np.ones((5, 7), np.uint8)
    hazard[2, 3] = 5
    np.save(tmp_path / "m.npy", hazard)
    assert np.array_equal(load_map(str(tmp_path / "m.npy")).hazard, hazard)
    cv2.imwrite(str(tmp_path / "m.png"), hazard)
    assert np.array_equal(load_map(str(tmp_path / "m.png")).hazard, hazard)


@pytest.mark.parametrize("content", [b"not a numpy file", b""])
def test_malformed_map_file(tmp_path, content):
    path = tmp_path / "bad.npy"
    path.write_bytes(content)
    with pytest.raises(InputError) as info:
        load_map(str(path))
    assert info.value.field == "map"


def test_bad_levels_and_unknown_name(tmp_path):
    np.save(tmp_path / "m.npy", np.full((4, 4), 9))
    with pytest.raises(InputError):
        load_map(str(tmp_path / "m.npy"))
    with pytest.raises(InputError, match="unknown map"):
        load_map("mountains")
