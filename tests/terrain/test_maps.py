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


def test_a_16_bit_png_keeps_its_walls(tmp_path):
    import cv2

    # levels 1..5 stored directly at 16 bits, and a 16-bit range quantised into five bands:
    # read at 8 bits (values / 256) every level became 1 and the walls vanished
    direct = np.ones((8, 8), np.uint16)
    direct[2, :] = 5
    cv2.imwrite(str(tmp_path / "direct.png"), direct)
    assert np.array_equal(load_map(str(tmp_path / "direct.png")).hazard, direct)
    bands = np.full((8, 8), 1000, np.uint16)
    bands[3, :] = 65535
    cv2.imwrite(str(tmp_path / "bands.png"), bands)
    hazard = load_map(str(tmp_path / "bands.png")).hazard
    assert (hazard[3] == 5).all() and (np.delete(hazard, 3, axis=0) == 1).all()


def test_a_map_header_is_read_with_this_numpy(tmp_path):
    # the header check must work on the numpy in use (a private reader it called had gone, so
    # the check silently passed and the whole file was read)
    # The file is a header and no data: only a header check can say what size it claims.
    with open(tmp_path / "big.npy", "wb") as fh:
        np.lib.format.write_array_header_1_0(
            fh, {"descr": "|u1", "fortran_order": False, "shape": (2001, 5)}
        )
    with pytest.raises(InputError, match="2000x2000"):
        load_map(str(tmp_path / "big.npy"))
