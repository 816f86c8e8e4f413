"""Field mill, odometry, cell sensing and radio links on hand-made terrain."""

import math

import numpy as np
import pytest
from physics_maps import hand_map

from marsbullet.bodies.physics import (
    SHORT_RANGE,
    MillSpec,
    OdometryNoise,
    PhysicsConfig,
    PhysicsWorld,
    RadioSpec,
)
from marsbullet.bodies.physics.radio import MAX_RAYS, rays_clear
from marsbullet.fields.base import Field

FLAT = hand_map(np.ones((20, 30)))
RIDGE = hand_map(np.where(np.arange(30)[None, :] == 15, 5, 1).repeat(20, axis=0))


class LinearField:
    """E = e0 + gx * x + gz * z [V/m], switched on at ``t_on`` (test-local Field)."""

    def __init__(self, e0=100.0, gx=10.0, gz=-50.0, t_on=0.0):
        self.e0, self.gx, self.gz, self.t_on = e0, gx, gz, t_on

    def value(self, points, t=0.0):
        p = np.asarray(points, float)
        on = 1.0 if t >= self.t_on else 0.0
        return on * (self.e0 + self.gx * p[..., 0] + self.gz * p[..., 2])


def test_linear_field_is_a_field():
    assert isinstance(LinearField(), Field)


def test_mill_reads_gain_times_field_at_the_mast():
    field = LinearField()
    ideal = MillSpec(noise=0.0, offset_max=0.0, lag=0.0, gain=2.0)
    with PhysicsWorld(FLAT, field=field) as world:
        rover = world.add_rover((10, 10), mill=ideal)
        world.run(2.0)
        readings = rover.mill.readings
        assert len(readings) == pytest.approx(40, abs=1)  # 20 Hz for 2 s
        r = readings[-1]
        x, y, _ = rover.mill_position()
        assert (r.x, r.y) == pytest.approx((x, y)) and x == pytest.approx(10.25, abs=0.01)
        assert r.z == pytest.approx(0.80, abs=0.005)  # mast height above the ground
        assert r.value == pytest.approx(2.0 * (100 + 10 * x - 50 * 0.80), rel=1e-3)


def test_mill_noise_offset_lag_and_saturation():
    spec = MillSpec(noise=7.5, offset_max=30.0, lag=0.1, gain=2.5)
    with PhysicsWorld(FLAT, field=LinearField(e0=1000.0, gx=0.0, gz=0.0, t_on=1.0)) as world:
        rover = world.add_rover((10, 10), mill=spec)
        world.run(3.0)
        mill = rover.mill
        vals = np.array([r.value for r in mill.readings])
        ts = np.array([r.t for r in mill.readings])
        settled = vals[ts > 2.0] - mill.offset
        assert abs(mill.offset) <= 30.0
        assert settled.mean() == pytest.approx(2500.0, abs=5.0)
        assert 4.0 < settled.std() < 11.0
        # first-order lag: ~63 % of the step one time constant after switch-on
        k = int(np.searchsorted(ts, 1.1 - 1e-9))
        assert 0.5 < (vals[k] - mill.offset) / 2500.0 < 0.75
    with PhysicsWorld(FLAT, field=LinearField(e0=1e6, gx=0.0, gz=0.0)) as world:
        rover = world.add_rover((10, 10))
        world.run(0.5)
        assert max(r.value for r in rover.mill.readings) == 20_000.0


@pytest.mark.parametrize("period", [0.1, 0.25])
def test_mill_keeps_20_hz_between_control_steps(period):
    """The world pauses physics where a sample is due, so 20 Hz holds at a 10 Hz or 4 Hz
    controller, and mid-period samples see where the mast really is at that instant."""
    cfg = PhysicsConfig(physics_dt=0.05 / 3, control_period=period)
    ideal = MillSpec(noise=0.0, offset_max=0.0, lag=0.0, gain=1.0)
    with PhysicsWorld(FLAT, cfg, field=LinearField()) as world:
        rover = world.add_rover((3, 10), mill=ideal)
        rover.command(0.2, 0.0)
        world.run(3.0)
        ts = np.array([r.t for r in rover.mill.readings])
        xs = np.array([r.x for r in rover.mill.readings])
        assert np.allclose(np.diff(ts), 0.05)
        assert len(ts) == pytest.approx(3.0 / 0.05, abs=1)
        moving = xs[ts > 1.0]
        step = np.diff(moving)  # the 0.7 m mast sways a little as the wheels pull
        assert np.all(step > 0.5 * 0.2 * 0.05) and step.mean() == pytest.approx(0.01, rel=0.05)


def test_odometry_noise_off_is_truth_on_is_bounded_drift():
    with PhysicsWorld(FLAT, seed=1) as world:
        clean = world.add_rover((3, 5))
        noisy = world.add_rover((3, 12), odometry_noise=OdometryNoise())
        for r in (clean, noisy):
            r.command(0.2, 0.05)
        world.run(30.0)
        assert clean.estimated_pose == clean.pose
        err = math.dist(noisy.estimated_pose.xy, noisy.pose.xy)
        assert 1e-4 < err < 0.5 and noisy.distance > 5.0


def test_cells_in_view_radius_and_line_of_sight():
    with PhysicsWorld(RIDGE) as world:
        rover = world.add_rover((12, 10))
        world.settle(0.5)
        disc = world.cells_in_view(rover, 2.5)
        assert len(disc) == 21  # lattice points with x^2 + y^2 <= 6.25
        assert {tuple(c) for c in disc} >= {(12, 10), (14, 10), (12, 8)}
        everything = {tuple(c) for c in world.cells_in_view(rover, 6)}
        seen = {tuple(c) for c in world.cells_in_view(rover, 6, line_of_sight=True)}
        assert seen < everything
        assert all(x <= 15 for x, _ in seen)  # nothing behind the ridge column x=15
        assert {(x, 10) for x in range(7, 16)} <= seen  # open ground and the ridge face
        assert {(x, y) for x, y in everything if x < 15 and abs(y - 10) <= 2} <= seen


def test_ridge_blocks_radio_until_antennas_are_raised():
    def link(terrain, extension=0.0, radio=SHORT_RANGE):
        with PhysicsWorld(terrain) as world:
            a = world.add_rover((10, 10), antenna_extension=extension)
            b = world.add_rover((20, 10), antenna_extension=extension)
            world.settle(0.5)
            return world.link_up(a, b, radio)

    assert link(FLAT)
    assert not link(RIDGE)  # 0.5 m antennas behind a 0.8-1.0 m block
    assert link(RIDGE, extension=0.7)  # 1.2 m antennas see over it
    assert not link(FLAT, radio=RadioSpec("tiny", range=5.0, bandwidth=1.0))


def test_rays_are_chunked_under_the_batch_limit():
    with PhysicsWorld(FLAT) as world:
        n = MAX_RAYS + 1234
        xy = np.random.default_rng(0).uniform(1, 19, (n, 2))
        down = rays_clear(
            world.client, np.column_stack([xy, np.full(n, 5.0)]), np.column_stack([xy, -np.ones(n)])
        )
        above = rays_clear(
            world.client,
            np.column_stack([xy, np.full(n, 2.0)]),
            np.column_stack([xy + 1, np.full(n, 2.0)]),
        )
        assert not down.any() and above.all()


def test_dropout_and_bandwidth_make_exchanges_take_time():
    radio = RadioSpec("test", range=100.0, bandwidth=1000.0, dropout=0.3)
    with PhysicsWorld(FLAT, seed=5) as world:
        a, b = world.add_rover((5, 5)), world.add_rover((9, 5))
        ups = [world.link_up(a, b, radio) for _ in range(400)]
        assert 0.6 < np.mean(ups) < 0.8
        clean = RadioSpec("clean", range=100.0, bandwidth=1000.0)
        transfer = world.exchange(a, b, clean, nbytes=2500)
        world.run(2.0)
        assert not transfer.done and transfer.progress == pytest.approx(0.8)
        world.run(1.0)
        assert transfer.done and transfer.t_done == pytest.approx(2.5)
        lossy = world.exchange(a, b, radio, nbytes=2500)
        world.run(10.0, until=lambda w: lossy.done)
        assert lossy.done and lossy.t_done - lossy.t_start > 2.5 and lossy.time_down > 0


def test_exchange_stalls_behind_a_ridge():
    with PhysicsWorld(RIDGE) as world:
        a, b = world.add_rover((10, 10)), world.add_rover((20, 10))
        transfer = world.exchange(a, b, SHORT_RANGE, nbytes=1000)
        world.run(1.0)
        assert transfer.sent == 0 and transfer.time_down == pytest.approx(1.0)


def test_mill_with_a_dust_devil_field_model():
    """The shipped paper-mode devil: the closer rover reads the stronger field."""
    from marsbullet.fields import DustDevil, make_field

    field = make_field("paper", [DustDevil(x=15.0, y=10.0, strength=25_000.0)])
    ideal = MillSpec(noise=0.0, offset_max=0.0, lag=0.0, gain=1.0)
    with PhysicsWorld(FLAT, field=field) as world:
        near, far = world.add_rover((12, 10), mill=ideal), world.add_rover((3, 10), mill=ideal)
        world.run(0.5)
        n, f = near.mill.readings[-1], far.mill.readings[-1]
        assert abs(n.value) > abs(f.value) > 0
        assert n.value == pytest.approx(float(field.value(np.array([n.x, n.y, n.z]), n.t)))


@pytest.mark.parametrize(
    "sight, short_needs_sight, long_needs_sight",
    [(True, True, True), ("data", True, False), (False, False, False)],
)
def test_radio_line_of_sight_chooses_which_links_ask_the_terrain(
    sight, short_needs_sight, long_needs_sight
):
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody

    with PhysicsWorld(FLAT) as world:
        body = PhysicsExplorationBody(world, 2, (10, 10), 3.0, 4.0, None, radio_line_of_sight=sight)
        asked = []

        def blocked(a, b, radio):  # as if a ridge stood between every pair
            asked.append(radio.name)
            return False

        world.link_up = blocked
        assert body.short_link(0, 1) is not short_needs_sight  # neighbours: in range
        assert body.long_link(0, 1) is not long_needs_sight
    assert asked == [
        n for n, needs in (("short", short_needs_sight), ("long", long_needs_sight)) if needs
    ]
