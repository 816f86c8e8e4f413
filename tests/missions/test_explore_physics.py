"""The exploration brain on the physics body: same brain, PyBullet rovers."""

import numpy as np
import pytest

from marsbullet.core.seeding import Streams
from marsbullet.missions.exploration import Params, run
from marsbullet.terrain.maps import generate_rugged, save_npz


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    path = tmp_path_factory.mktemp("maps") / "small.npz"
    save_npz(generate_rugged(Streams(3), 12, 12), path)
    return str(path)


def _strip_timing(rec):
    return {k: v for k, v in rec.items() if k != "timing"}


def test_physics_body_explores_the_map_with_the_same_brain(small_map):
    params = dict(map=small_map, strategy="base", robots=2, connection_time=30, body="physics")
    rec = run(Params(**params), 0)
    assert rec["completed"], rec
    assert rec["tipped"] == 0
    assert rec["exchanges"] >= 1  # the base-station protocol ran on radios over the terrain
    assert rec["sim_time"] > 0 and rec["distance_driven"] > 2.0 * rec["moves"] * 0.5
    grid = run(Params(**{**params, "body": "grid"}), 0)
    # a rover needs at least as many cell moves as the grid body to cover the same map
    assert rec["accessible_cells"] == grid["accessible_cells"]
    assert rec["steps"] >= 0.5 * grid["steps"]
    # same seed, fresh world: identical record apart from wall-clock timing
    again = run(Params(**params), 0)
    assert _strip_timing(again) == _strip_timing(rec)
    assert np.isfinite(rec["movement_per_cell"])
    assert 0.2 < rec["kinematic_share"] <= 1.0  # fidelity adaptive, the default


def test_full_fidelity_is_a_parameter_and_drives_nothing_kinematically(small_map):
    params = dict(map=small_map, strategy="base", robots=1, connection_time=30, body="physics")
    rec = run(Params(**params, fidelity="full"), 0)
    assert rec["params"]["fidelity"] == "full" and rec["kinematic_share"] == 0.0
    assert rec["completed"]


def test_a_physics_run_never_imports_numba():
    # missions.exploration.KERNELS: the physics body plans with the numpy kernels, so its
    # process never loads numba's LLVM (~110 MB of RSS); a grid run does. Nor scipy: the
    # heightfield interpolates with numpy (~26 MB of imports saved).
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from marsbullet.missions.exploration import Params, run\n"
        "run(Params(map='random', size=(12, 12), robots=2, body='{body}', max_steps=3), 0)\n"
        "print(*(m in sys.modules for m in ('numba', 'llvmlite', 'scipy')))\n"
    )
    out = {
        body: subprocess.run(
            [sys.executable, "-c", code.format(body=body)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()[-3:]
        for body in ("physics", "grid")
    }
    assert out["physics"] == ["False", "False", "False"]
    assert out["grid"][:2] == ["True", "True"]
