"""The link model against closed forms: free space, knife edge (exact Fresnel integrals and
ITU-R P.526), Deygout, BPSK error rates, shadowing and the per-pair cache."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.special import fresnel

from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams
from marsbullet.terrain import link
from marsbullet.terrain.heightfield import GridFrame, Heightfield
from marsbullet.terrain.link import (
    LONG,
    SHORT,
    LinkModel,
    Preset,
    Radio,
    deygout_loss,
    free_space_loss,
    fresnel_v,
    knife_edge_loss,
    preset,
)

TOL = 0.5  # [dB] the tolerance against the closed forms


def heights(w: int, h: int, cell: float = 2.0, spacing: float = 0.5, z=None) -> Heightfield:
    k = round(cell / spacing)
    arr = np.zeros((h * k, w * k)) if z is None else np.asarray(z, dtype=np.float64)
    return Heightfield(arr, GridFrame(w, h, cell), spacing)


def radio(name: str = "test", **kw) -> Radio:
    base = dict(
        frequency=401e6,
        tx_power=30.0,
        tx_gain=0.0,
        rx_gain=0.0,
        bandwidth=8e3,
        noise_figure=4.0,
        bit_rate=8e3,
        exponent=2.0,
        sigma=0.0,
    )
    return Radio(name, **{**base, **kw})


def budget_preset(**kw) -> Preset:
    return Preset("test", "budget", short=radio("short", **kw), long=radio("long", **kw))


def exact_knife_edge(v: float) -> float:
    """-20 log10 |F(v)| from the Fresnel integrals (the loss J(v) approximates)."""
    s, c = fresnel(v)
    return -20.0 * math.log10(math.sqrt(0.5 * ((0.5 - c) ** 2 + (0.5 - s) ** 2)))


# -------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("d, f, expected", [(1000.0, 2.4e9, 100.05), (100.0, 401e6, 64.51)])
def test_free_space_loss_is_the_textbook_number(d, f, expected):
    # 32.45 + 20 log10(f / MHz) + 20 log10(d / km): the engineer's form of 20 log10(4 pi d f / c)
    textbook = 32.45 + 20 * math.log10(f / 1e6) + 20 * math.log10(d / 1000.0)
    assert free_space_loss(d, f) == pytest.approx(textbook, abs=0.01)
    assert free_space_loss(d, f) == pytest.approx(expected, abs=0.01)


@pytest.mark.parametrize("cells, frequency", [(5, 401e6), (40, 401e6), (40, 2.437e9), (90, 5e9)])
def test_the_model_over_open_ground_is_free_space(cells, frequency):
    # exponent 2, free space at 1 m, masts tall enough that the ground is out of every Fresnel
    # zone: the model's whole loss is the free-space loss of the distance
    hf = heights(cells + 2, 3)
    model = LinkModel(
        hf, budget_preset(frequency=frequency), Streams(0), rover_antenna=40.0, base_antenna=40.0
    )
    a, b = model.endpoint(cells + 3), model.endpoint(2 * cells + 3)
    got = model.budget(LONG, a, b)
    d = cells * 2.0
    assert got.distance == pytest.approx(d)
    assert got.diffraction == 0.0
    assert got.path_loss + got.diffraction == pytest.approx(free_space_loss(d, frequency), abs=TOL)
    # and the budget adds up: P_rx = P_tx + G - L
    assert got.rx_power == pytest.approx(30.0 - free_space_loss(d, frequency), abs=TOL)


@pytest.mark.parametrize("v", [-0.7, -0.4, 0.0, 0.5, 1.0, 2.0, 3.5, 8.0])
def test_knife_edge_loss_matches_the_fresnel_integrals(v):
    assert knife_edge_loss(v) == pytest.approx(exact_knife_edge(v), abs=TOL)


def test_knife_edge_loss_is_itu_r_p526():
    assert knife_edge_loss(0.0) == pytest.approx(6.9 + 20 * math.log10(math.sqrt(1.01) - 0.1))
    assert knife_edge_loss(0.0) == pytest.approx(6.0, abs=0.1)  # a grazing edge: 6 dB
    assert knife_edge_loss(-0.78) == 0.0 and knife_edge_loss(-3.0) == 0.0
    assert knife_edge_loss(-0.77) > 0.0


def test_bpsk_error_rates_are_the_textbook_ones():
    # BPSK: BER 1e-5 at Eb/N0 = 9.6 dB, 7.7e-4 at 6 dB (erfc(sqrt(Eb/N0)) / 2)
    assert link.bit_error_rate(9.6) == pytest.approx(1.0e-5, rel=0.1)
    assert link.bit_error_rate(6.0) == pytest.approx(2.39e-3, rel=0.02)
    bits = 8192
    ebn0 = link.required_ebn0(bits, 0.1)
    assert link.packet_error_rate(ebn0, bits) == pytest.approx(0.1, rel=1e-6)
    assert link.packet_error_rate(ebn0 + 1.0, bits) < 0.01
    assert link.packet_error_rate(ebn0 - 1.0, bits) > 0.1


# -------------------------------------------------------------------------- diffraction
def ridge_heights(w: int, column: int, top: float) -> Heightfield:
    """Flat ground, a ridge one vertex wide at vertex column ``column``, ``top`` metres high."""
    z = np.zeros((3 * 4, w * 4))
    z[:, column] = top
    return heights(w, 3, z=z)


@pytest.mark.parametrize("top", [9.0, 10.5, 12.0, 15.0])
def test_a_ridge_between_two_antennas_costs_the_knife_edge_loss(top):
    # cells 0 and 20 of the middle row: antennas at x = 1 m and 41 m; the ridge on vertex
    # column 41 at x = (41 + 0.5) * 0.5 = 20.75 m: d1 = 19.75 m, d2 = 20.25 m
    mast = 10.0
    hf = ridge_heights(22, 41, top)
    p = budget_preset()
    model = LinkModel(hf, p, Streams(0), rover_antenna=mast, base_antenna=mast)
    a, b = model.endpoint(22 + 0), model.endpoint(22 + 20)
    got = model.budget(SHORT, a, b)
    d1, d2 = 20.75 - 1.0, 41.0 - 20.75
    bulge = d1 * d2 / (2 * link.MARS_RADIUS)
    v = fresnel_v(top - bulge - mast, d1, d2, p.short.wavelength)
    assert got.diffraction == pytest.approx(knife_edge_loss(v), abs=TOL)
    assert got.diffraction == pytest.approx(exact_knife_edge(v), abs=TOL)
    assert got.clear is (top < mast)
    # the same pair without the ridge: the ridge's whole cost is the knife edge
    flat = LinkModel(heights(22, 3), p, Streams(0), rover_antenna=mast, base_antenna=mast)
    assert flat.budget(SHORT, a, b).margin - got.margin == pytest.approx(knife_edge_loss(v))


def test_deygout_with_one_obstacle_is_the_single_edge():
    s = np.linspace(1.0, 99.0, 197)
    z = np.full_like(s, -50.0)  # the ground far below every Fresnel zone
    z[60] = 3.0
    lam = 0.75
    v = fresnel_v(3.0 - 1.0, s[60], 100.0 - s[60], lam)
    single = knife_edge_loss(v)
    for depth in (1, 2, 3):
        assert deygout_loss(s, z, 0.0, 1.0, 100.0, 1.0, lam, depth) == pytest.approx(single)
    # a second obstacle behind the first: depth 1 sees one edge, depth 2 both
    z[150] = 2.5
    assert deygout_loss(s, z, 0.0, 1.0, 100.0, 1.0, lam, 1) == pytest.approx(single)
    assert deygout_loss(s, z, 0.0, 1.0, 100.0, 1.0, lam, 2) > single + 3.0


def test_deygout_main_edge_and_sub_path_edges_add_up():
    lam, za, zb, length = 0.75, 1.0, 1.0, 100.0
    s = np.array([30.0, 60.0])
    z = np.array([2.0, 3.0])
    v_main = fresnel_v(3.0 - 1.0, 60.0, 40.0, lam)  # the edge at 60 m blocks more
    # sub-path 0 m -> 60 m (line from 1 m to 3 m): the edge at 30 m is 0 m above it
    v_sub = fresnel_v(2.0 - 2.0, 30.0, 30.0, lam)
    expected = knife_edge_loss(v_main) + knife_edge_loss(v_sub)
    assert deygout_loss(s, z, 0.0, za, length, zb, lam, 2) == pytest.approx(expected)


def test_deygout_recurses_on_both_sides_of_the_main_edge_with_its_own_ends():
    # a main edge at 50 m with one lesser edge on each side, at a start 0 m and an end 120 m
    # at different heights: each sub-path is judged from its own ends, one level down
    lam, s0, z0, s1, z1 = 0.75, 0.0, 1.0, 120.0, 2.5
    s = np.array([20.0, 50.0, 90.0])
    z = np.array([2.6, 5.0, 4.4])

    def v(zk, sk, a, za, b, zb):  # v of an edge at (sk, zk) over the line (a, za) -> (b, zb)
        return fresnel_v(zk - (za + (zb - za) * (sk - a) / (b - a)), sk - a, b - sk, lam)

    main = v(5.0, 50.0, s0, z0, s1, z1)
    left = v(2.6, 20.0, s0, z0, 50.0, 5.0)
    right = v(4.4, 90.0, 50.0, 5.0, s1, z1)
    assert main > 0 and left > -0.78 and right > -0.78  # all three count
    assert deygout_loss(s, z, s0, z0, s1, z1, lam, 1) == pytest.approx(knife_edge_loss(main))
    assert deygout_loss(s, z, s0, z0, s1, z1, lam, 2) == pytest.approx(
        knife_edge_loss(main) + knife_edge_loss(left) + knife_edge_loss(right)
    )
    assert deygout_loss(s, z, s0, z0, s1, z1, lam, 0) == 0.0
    # below the line of sight (v <= 0) the main edge is not searched behind
    low = np.array([0.5, 1.2, 0.8])
    assert deygout_loss(s, low, s0, z0, s1, z1, lam, 3) == pytest.approx(
        deygout_loss(s, low, s0, z0, s1, z1, lam, 1)
    )


def test_a_clear_path_pays_its_ground_once():
    # flat ground 0.5 m under both antennas: one edge (the ground at mid-path), no sub-paths
    s = np.linspace(0.5, 999.5, 1999)
    z = np.zeros_like(s)
    lam = link.C / 401e6
    got = deygout_loss(s, z, 0.0, 0.5, 1000.0, 0.5, lam)
    assert got == pytest.approx(knife_edge_loss(fresnel_v(-0.5, 500.0, 500.0, lam)), abs=0.01)
    assert 4.0 < got < 6.0


@pytest.mark.parametrize("name", ["uhf", "wifi"])
def test_the_preset_exponent_gives_the_plane_earth_loss_over_flat_ground(name):
    # two rover antennas (0.5 m) 1 km apart over flat ground: log-distance + the ground's knife
    # edge = the two-ray plane-earth loss 40 log10(d) - 20 log10(h1 h2)
    p = replace(
        preset(name),
        short=replace(preset(name).short, sigma=0.0),
        long=replace(preset(name).long, sigma=0.0),
    )
    w = 503
    model = LinkModel(heights(w, 3), p, Streams(0))
    got = model.budget(LONG, model.endpoint(w + 1), model.endpoint(w + 501))
    assert got.distance == pytest.approx(1000.0)
    plane_earth = 40 * math.log10(1000.0) - 20 * math.log10(0.5 * 0.5)
    assert got.path_loss + got.diffraction == pytest.approx(plane_earth, abs=TOL)


# -------------------------------------------------------------------------- shadowing, cache
def rough_model(seed: int, power: float | None = None) -> LinkModel:
    """Wi-Fi over 40 x 32 m of rough ground (0.4 m bumps); ``power`` W low enough and only
    some links are up."""
    rng = np.random.default_rng(5)
    z = rng.normal(0.0, 0.4, (16 * 4, 20 * 4))
    return LinkModel(heights(20, 16, z=z), preset("wifi", power), Streams(seed))


def test_shadowing_is_seeded_per_unordered_pair_and_not_by_query_order():
    draws = np.random.default_rng(1).integers(0, 320, (60, 2))
    pairs = [(2 * int(a), 2 * int(b) + int(a % 2)) for a, b in draws]
    first = rough_model(7)
    forward = [first.budget(LONG, a, b).shadowing for a, b in pairs]
    second = rough_model(7)
    backward = [second.budget(LONG, b, a).shadowing for a, b in reversed(pairs)][::-1]
    assert forward == backward
    other = rough_model(8)
    moved = [other.budget(LONG, a, b).shadowing for a, b in pairs]
    assert sum(f != m for f, m in zip(forward, moved, strict=True)) > 55
    sigma = preset("wifi").long.sigma
    z = np.array([first._shadow(2 * i, 2 * i + 2) for i in range(4000)])
    assert abs(z.mean()) < 0.05 and abs(z.std() - 1.0) < 0.05
    assert first.budget(LONG, 0, 10).shadowing == pytest.approx(sigma * first._shadow(0, 10))
    # one draw per pair: both radios see the same obstruction, each by its own sigma
    assert first.budget(SHORT, 0, 10).shadowing == first.budget(LONG, 0, 10).shadowing


def test_the_cache_returns_the_pair_asked_for():
    rng = np.random.default_rng(3)
    model = rough_model(1, power=1e-6)
    pairs = [tuple(int(e) for e in rng.integers(0, 640, 2)) for _ in range(300)]
    pairs += [(a, b + 1) for a, b in pairs[:50]]  # neighbours of pairs already cached
    pairs += [(b, a) for a, b in pairs[:50]]  # both orders
    for a, b in pairs:
        model.up(SHORT, a, b)  # fill the cache in this order
    for a, b in rng.permutation(np.array(pairs)):
        a, b = int(a), int(b)
        fresh = rough_model(1, power=1e-6)  # nothing cached: computed for this pair alone
        assert model.budget(LONG, a, b) == fresh.budget(LONG, a, b)
        assert model.up(SHORT, a, b) is fresh.budget(SHORT, a, b).up
    ups = [model.up(LONG, a, b) for a, b in pairs]
    assert 0 < sum(ups) < len(ups)  # the pairs differ, or the check above proves nothing


def test_the_base_mast_and_a_rover_on_the_same_cell_are_different_endpoints():
    model = rough_model(1)
    rover, mast = model.endpoint(44), model.endpoint(44, base=True)
    far = model.endpoint(300)
    assert mast == rover + 1
    assert model.budget(LONG, rover, far) != model.budget(LONG, mast, far)


# -------------------------------------------------------------------------- bad input
def test_unknown_preset_and_bad_power_name_the_field():
    with pytest.raises(InputError) as exc:
        preset("lora")
    assert exc.value.field == "radio"
    for bad in (-1.0, 0.0, math.nan):
        with pytest.raises(InputError) as exc:
            preset("uhf", bad)
        assert exc.value.field == "radio_power"
    with pytest.raises(InputError) as exc:
        preset("paper", 1.0)
    assert exc.value.field == "radio_power"
    assert preset("uhf", 1.0).long.tx_power == pytest.approx(30.0)


@pytest.mark.parametrize(
    "field, value",
    [
        ("frequency", -4e8),
        ("bandwidth", 0.0),
        ("bit_rate", math.inf),
        ("sigma", -1.0),
        ("noise_figure", -2.0),
        ("max_per", 1.0),
        ("packet_bytes", 0),
        ("tx_power", math.nan),
    ],
)
def test_a_bad_radio_names_its_field(field, value):
    with pytest.raises(InputError) as exc:
        radio("long", **{field: value})
    assert exc.value.field == f"radio.long.{field}"


def test_the_presets_numbers():
    uhf, wifi = preset("uhf"), preset("wifi")
    assert uhf.long.frequency == 401e6 and uhf.long.tx_power == pytest.approx(36.99, abs=0.01)
    # ranges over flat ground without shadowing: kilometres for UHF, hundreds of metres for Wi-Fi
    assert 2000 < uhf.short.range_free(6.0) < uhf.long.range_free(6.0) < 10_000
    assert 150 < wifi.short.range_free(6.0) < wifi.long.range_free(6.0) < 1000
    assert wifi.short.sensitivity == pytest.approx(-90.7, abs=0.5)  # datasheets: -88 to -92
    assert wifi.long.sensitivity == pytest.approx(-98.5, abs=0.5)  # datasheets: -95 to -98


def test_the_link_budget_by_hand():
    # unequal gains (a swapped sign cannot hide), log-distance loss from d0 = 2 m, L0 = 50 dB
    r = radio(tx_power=27.0, tx_gain=3.0, rx_gain=1.5, exponent=2.5, d0=2.0, l0=50.0)
    assert r.max_loss() == pytest.approx(27.0 + 3.0 + 1.5 - r.sensitivity, abs=1e-12)
    budget = r.max_loss() - 50.0
    assert r.range_free() == pytest.approx(2.0 * 10.0 ** (budget / 25.0), rel=1e-12)
    assert r.range_free(6.0) == pytest.approx(2.0 * 10.0 ** ((budget - 6.0) / 25.0), rel=1e-12)
    # the range is where the loss uses up the budget, with or without extra loss
    assert r.path_loss(r.range_free()) == pytest.approx(r.max_loss(), abs=1e-9)
    assert r.path_loss(r.range_free(6.0)) + 6.0 == pytest.approx(r.max_loss(), abs=1e-9)


def test_a_bad_power_says_what_it_must_be():
    with pytest.raises(InputError) as exc:
        link.dbm(math.inf, "radio_power")
    assert exc.value.message == "must be a finite power in W, got inf"
    with pytest.raises(InputError) as exc:
        link.dbm(-2, "power")
    assert (exc.value.field, exc.value.message) == ("power", "must be > 0 W, got -2")
    assert link.dbm(0.001) == pytest.approx(0.0) and link.dbm(5.0) == pytest.approx(
        36.9897, abs=1e-4
    )


def test_every_radio_refusal_names_its_field_and_says_what_it_must_be():
    def refusal(call):
        with pytest.raises(InputError) as exc:
            call()
        return exc.value.field, exc.value.message

    assert refusal(lambda: radio("long", bandwidth=-5.0)) == (
        "radio.long.bandwidth",
        "must be a positive number, got -5.0",
    )
    assert refusal(lambda: radio("s", rx_gain=math.inf)) == ("radio.s.rx_gain", "must be finite")
    assert refusal(lambda: radio("s", noise_figure=-0.5)) == (
        "radio.s.noise_figure",
        "must be >= 0 dB, got -0.5",
    )
    assert radio("s", noise_figure=0.0, sigma=0.0).noise_figure == 0.0  # 0 dB is allowed
    assert refusal(lambda: radio("s", sigma=-1.0)) == ("radio.s.sigma", "must be >= 0 dB, got -1.0")
    assert refusal(lambda: radio("s", l0=math.nan)) == (
        "radio.s.l0",
        "must be finite (or None: free space at d0)",
    )
    assert radio("s", l0=40.0).reference_loss == 40.0
    assert refusal(lambda: radio("s", packet_bytes=True)) == (
        "radio.s.packet_bytes",
        "must be a positive integer, got True",
    )
    assert radio("s", packet_bytes=1).packet_bytes == 1  # one byte is a packet
    assert refusal(lambda: radio("s", max_per=0.0)) == (
        "radio.s.max_per",
        "must be in (0, 1), got 0.0",
    )
    assert refusal(lambda: Preset("mine", "budget", short=radio("s"))) == (
        "radio",
        "preset 'mine': a link budget needs both radios",
    )
    assert Preset("mine", "ray").short is None  # only a budget needs radios
    assert refusal(lambda: preset("paper", 2.0)) == (
        "radio_power",
        "radio 'paper' has no link budget: use uhf or wifi",
    )
    assert refusal(lambda: preset(3)) == (
        "radio",
        "unknown radio 3: use one of paper, ray, uhf, wifi",
    )
    hf = heights(4, 4)
    streams = Streams(0)
    assert refusal(lambda: LinkModel(hf, preset("paper"), streams)) == (
        "radio",
        "the paper's range-only links need no link model",
    )
    assert refusal(lambda: LinkModel(hf, preset("uhf"), streams, base_antenna=-1.0)) == (
        "base_antenna",
        "must be a height >= 0 m, got -1.0",
    )
    assert refusal(lambda: LinkModel(hf, preset("uhf"), streams, rover_antenna=math.nan))[0] == (
        "rover_antenna"
    )
    assert LinkModel(hf, preset("uhf"), streams, rover_antenna=0.0).rover_antenna == 0.0


def test_a_new_power_goes_to_both_radios():
    uhf = preset("uhf", 2.0)
    assert uhf.short.tx_power == uhf.long.tx_power == pytest.approx(link.dbm(2.0))
    assert uhf.short.frequency == preset("uhf").short.frequency  # nothing else changes


def test_the_shadowing_hash_is_splitmix64():
    # the published first outputs of splitmix64 from states 0 and 1
    assert link._mix(0) == 0xE220A8397B1DCDAF
    assert link._mix(1) == 0x910A2DEC89025CC1


def test_the_link_model_reads_each_pair_once_whichever_end_asks():
    rng = np.random.default_rng(2)
    hf = heights(4, 3, z=rng.normal(0.0, 0.4, (12, 16)))
    model = LinkModel(hf, budget_preset(sigma=4.0), Streams(3))
    ends = [model.endpoint(c, base) for c in range(12) for base in (False, True)]
    assert model.codes == 24 and ends == list(range(24))
    keys = set()
    for a, b in itertools.combinations(ends, 2):
        key = model._key(a, b)
        assert key == model._key(b, a) == a * 24 + b  # the lower code first
        keys.add(key)
        for r in (SHORT, LONG):
            assert model.up(r, b, a) == model.up(r, a, b) == model.budget(r, a, b).up
            assert model.ups(r)[key] == model.budget(r, b, a).up
    assert len(keys) == 24 * 23 // 2  # every unordered pair its own key


def test_an_endpoint_is_its_cells_centre_at_its_antennas_height():
    hf = heights(4, 3)
    model = LinkModel(hf, budget_preset(), Streams(0), rover_antenna=0.4, base_antenna=2.5)
    assert model._antenna(model.endpoint(6)) == (2 * 2.0 + 1.0, 1 * 2.0 + 1.0, 0.4)  # (2, 1)
    assert model._antenna(model.endpoint(11, base=True)) == (7.0, 5.0, 2.5)  # (3, 2), a mast
    for bad in (-1, 12):
        with pytest.raises(ValueError, match=f"cell {bad} is off the map"):
            model._antenna(2 * bad)


def test_the_link_profile_reads_the_heightfields_own_surface():
    rng = np.random.default_rng(4)
    hf = heights(5, 4, z=rng.normal(0.0, 0.5, (16, 20)))
    model = LinkModel(hf, budget_preset(), Streams(0))
    x = rng.uniform(-1.0, 11.0, 200)  # past the edges too: clamped as the surface is
    y = rng.uniform(-1.0, 9.0, 200)
    height = hf.height_xy
    assert np.allclose(
        model._heights(x.copy(), y.copy()), [height(a, b) for a, b in zip(x, y, strict=True)]
    )


def test_a_budget_is_the_link_equation():
    r = radio(tx_power=30.0, tx_gain=2.0, rx_gain=1.0, sigma=4.0, bit_rate=4e3, packet_bytes=64)
    b = link._budget(r, 800.0, False, 7.5, -0.6)
    rx = 30.0 + 2.0 + 1.0 - r.path_loss(800.0) - 7.5 - 4.0 * -0.6
    assert (b.distance, b.clear, b.path_loss, b.diffraction) == (
        800.0,
        False,
        r.path_loss(800.0),
        7.5,
    )
    assert b.shadowing == pytest.approx(-2.4) and b.rx_power == pytest.approx(rx)
    assert b.snr == pytest.approx(rx - r.noise_floor)
    assert b.margin == pytest.approx(rx - r.sensitivity)
    ebn0 = b.snr + 10.0 * math.log10(8e3 / 4e3)
    assert b.per == pytest.approx(link.packet_error_rate(ebn0, 512))
    assert b.up is (b.margin >= 0.0)
    assert b.throughput == (pytest.approx(4e3 * (1.0 - b.per)) if b.up else 0.0)
    far = link._budget(r, 1e7, True, 0.0, 0.0)  # out of range: down, nothing carried
    assert not far.up and far.throughput == 0.0


def test_radio_heights_are_cached_per_content_seed_and_config_last_four_kept():
    from marsbullet.terrain.heightfield import HeightfieldConfig
    from marsbullet.terrain.maps import TerrainMap

    link._HEIGHTS.clear()
    cfg = HeightfieldConfig(cell_size=2.0)
    hazard = np.ones((6, 6), np.uint8)

    def site(level: float, meta) -> TerrainMap:
        rugged = np.zeros((6, 6))
        return TerrainMap(hazard, rugged, np.full((6, 6), level), meta=meta)

    maps = [site(k / 10, {"seed": 1}) for k in range(5)]
    first = link.radio_heightfield(maps[0], cfg)
    assert link.radio_heightfield(maps[0], cfg) is first
    again = site(0.0, {"seed": 1})  # the same content
    assert link.radio_heightfield(again, cfg) is first
    other_seed = site(0.0, {"seed": 2})
    assert link.radio_heightfield(other_seed, cfg) is not first
    no_meta = site(0.0, None)  # no seed recorded: as seed 0
    assert link.radio_heightfield(no_meta, cfg) is not first
    link._HEIGHTS.clear()
    built = [link.radio_heightfield(m, cfg) for m in maps[:4]]
    assert link.radio_heightfield(maps[0], cfg) is built[0]  # used again: the newest now
    link.radio_heightfield(maps[4], cfg)  # a fifth map: the least recently used goes
    assert len(link._HEIGHTS) == 4
    assert link.radio_heightfield(maps[0], cfg) is built[0]
    assert link.radio_heightfield(maps[1], cfg) is not built[1]  # it was the one evicted
    link._HEIGHTS.clear()


def test_a_pairs_profile_is_the_line_between_its_antennas_over_the_surface():
    rng = np.random.default_rng(6)
    hf = heights(6, 5, z=rng.normal(0.0, 0.5, (20, 24)))
    model = LinkModel(hf, budget_preset(), Streams(0), rover_antenna=0.5, base_antenna=3.0)
    a, b = model.endpoint(1 * 6 + 0), model.endpoint(4 * 6 + 5, base=True)  # (0,1) -> (5,4)
    distance, s, z, za, zb = model.profile(b, a)  # asked from either end: one orientation
    (xa, ya), (xb, yb) = (1.0, 3.0), (11.0, 9.0)
    assert distance == pytest.approx(math.hypot(10.0, 6.0))
    assert za == pytest.approx(hf.height_xy(xa, ya) + 0.5)
    assert zb == pytest.approx(hf.height_xy(xb, yb) + 3.0)
    n = math.ceil(distance / (0.5 * hf.spacing))
    t = np.arange(1, n) / n
    assert np.allclose(s, t * distance)
    bulge = s * (distance - s) / (2.0 * link.MARS_RADIUS)  # Mars curves away under the path
    want = [hf.height_xy(xa + f * (xb - xa), ya + f * (yb - ya)) for f in t] - bulge
    assert np.allclose(z, want, atol=1e-12)


def test_line_of_sight_is_judged_on_the_line_between_the_antennas():
    # a 2 m ridge between two cells 10 m apart: a ray preset's link is down at rover height,
    # up once the far antenna is a 6 m mast (the line slopes over the ridge); a rover and the
    # mast on one cell see each other (no ground between them)
    z = np.zeros((4, 24))
    z[:, 10] = 2.0
    hf = heights(6, 1, z=z)
    ray = preset("ray")
    for rover, base, clear in ((0.5, 0.5, False), (0.5, 6.0, True)):
        model = LinkModel(hf, ray, Streams(0), rover_antenna=rover, base_antenna=base)
        a, b = model.endpoint(0), model.endpoint(5, base=True)
        got = model.budget(SHORT, a, b)
        assert (got.clear, got.up, got.distance) == (clear, clear, 10.0)
    model = LinkModel(hf, ray, Streams(0))
    same = model.budget(LONG, model.endpoint(3), model.endpoint(3, base=True))
    assert same.clear is True and same.up is True and same.distance == 0.0


def test_the_two_radios_of_a_budget_are_judged_each_by_its_own_numbers():
    hf = heights(8, 1)
    short, long_ = radio("short", tx_power=10.0), radio("long", tx_power=40.0)
    model = LinkModel(hf, Preset("two", "budget", short=short, long=long_), Streams(0))
    a, b = model.endpoint(0), model.endpoint(7)
    assert model.budget(LONG, a, b).rx_power - model.budget(SHORT, a, b).rx_power == pytest.approx(
        30.0
    )
    # the Deygout depth of the model is the one asked for
    z = np.zeros((4, 32))
    z[:, [8, 16, 24]] = [3.0, 4.0, 3.0]
    rough = heights(8, 1, z=z)
    d1 = LinkModel(rough, budget_preset(), Streams(0), depth=1).budget(SHORT, a, b).diffraction
    d3 = LinkModel(rough, budget_preset(), Streams(0), depth=3).budget(SHORT, a, b).diffraction
    assert d3 > d1 > 0.0
    # a power asked of the model's preset reaches its radios
    assert link.link_model(hf, "uhf", Streams(0), 2.0).preset.long.tx_power == pytest.approx(
        link.dbm(2.0)
    )


def test_shadowing_is_splitmix64_of_the_pair_and_the_runs_key_through_box_muller():
    model = LinkModel(heights(4, 4), budget_preset(sigma=4.0), Streams(9))
    state = Streams(9).sequence("radio", link._SHADOW_KEY).generate_state(2, np.uint64)
    k0, k1 = int(state[0]), int(state[1])

    def splitmix(x):  # the published finaliser, written out again
        m = (1 << 64) - 1
        x = (x + 0x9E3779B97F4A7C15) & m
        x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & m
        x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & m
        return x ^ (x >> 31)

    for lo, hi in ((0, 1), (3, 17), (5, 30), (12, 12)):
        h1 = splitmix(k0 ^ splitmix(lo ^ splitmix(hi ^ k1)))
        h2 = splitmix(h1 ^ k1)
        u1 = ((h1 >> 11) + 0.5) / 2.0**53
        u2 = (h2 >> 11) / 2.0**53
        want = math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
        assert model._shadow(hi, lo) == model._shadow(lo, hi) == pytest.approx(want, abs=1e-15)


def test_a_budget_at_the_edge_of_range():
    # half a dB of margin left: up, with a packet error rate just under max_per; bandwidth
    # twice the bit rate, so Eb/N0 is the SNR plus 3 dB
    r = radio(bandwidth=8e3, bit_rate=4e3, packet_bytes=64, exponent=2.5)
    b = link._budget(r, r.range_free(0.5), True, 0.0, 0.0)
    assert b.margin == pytest.approx(0.5, abs=1e-9) and b.up
    ebn0 = b.snr + 10.0 * math.log10(2.0)
    assert b.per == pytest.approx(link.packet_error_rate(ebn0, 512), rel=1e-12)
    assert 0.01 < b.per < r.max_per
    assert b.throughput == pytest.approx(4e3 * (1.0 - b.per), rel=1e-12)
    past = link._budget(r, r.range_free(-0.2), True, 0.0, 0.0)  # 0.2 dB short: down
    assert past.margin == pytest.approx(-0.2, abs=1e-9) and not past.up and past.throughput == 0.0


def test_deygout_sub_paths_are_searched_one_level_down_with_the_wavelength():
    # a main edge at 50 m; each sub-path has two samples, its own main edge off its line
    # (a wavelength-dependent v) and a second edge just above the line behind it, which a
    # third level would count
    lam, s0, z0, s1, z1 = 0.9, 0.0, 1.0, 120.0, 2.5
    s = np.array([15.0, 30.0, 50.0, 75.0, 95.0])
    z = np.array([3.4, 4.6, 6.0, 5.5, 4.2])

    def v(k, a, za, b, zb):
        return fresnel_v(z[k] - (za + (zb - za) * (s[k] - a) / (b - a)), s[k] - a, b - s[k], lam)

    main, left, right = v(2, s0, z0, s1, z1), v(0, s0, z0, 50.0, 6.0), v(3, 50.0, 6.0, s1, z1)
    two = knife_edge_loss(main) + knife_edge_loss(left) + knife_edge_loss(right)
    assert deygout_loss(s, z, s0, z0, s1, z1, lam, 2) == pytest.approx(two, rel=1e-12)
    third = knife_edge_loss(v(1, 15.0, 3.4, 50.0, 6.0)) + knife_edge_loss(v(4, 75.0, 5.5, s1, z1))
    assert deygout_loss(s, z, s0, z0, s1, z1, lam, 3) == pytest.approx(two + third, rel=1e-12)


def test_the_profile_reads_heightfields_one_or_two_vertices_wide():
    rng = np.random.default_rng(1)
    for shape in ((1, 8), (2, 8), (8, 1), (8, 2)):
        rows, cols = shape
        z = rng.normal(0.0, 1.0, shape)
        hf = Heightfield(z, GridFrame(cols, rows, 0.5), 0.5)  # one vertex per 0.5 m cell
        model = LinkModel(hf, budget_preset(), Streams(0))
        x = rng.uniform(-0.5, cols * 0.5 + 0.5, 50)
        y = rng.uniform(-0.5, rows * 0.5 + 0.5, 50)
        want = hf.height_at(np.stack([x, y], axis=-1))  # the documented surface (scipy's)
        assert np.allclose(model._heights(x.copy(), y.copy()), want), shape


def test_a_ridge_only_the_true_line_of_sight_clears():
    # a rover at 0.5 m looks up at a 3 m mast 10 m away over a ridge 7.75 m along: the line is
    # at 0.5 + 2.5 * 0.775 = 2.4375 m there, so a 2.4 m ridge is under it and a 2.5 m one not
    for top, clear in ((2.4, True), (2.5, False)):
        z = np.zeros((4, 24))
        z[:, 17] = top  # vertex x = 8.75 m; the rover's cell centre is at 1 m, the mast's at 11 m
        hf = heights(6, 1, z=z)
        model = LinkModel(hf, preset("ray"), Streams(0), rover_antenna=0.5, base_antenna=3.0)
        a, b = model.endpoint(0), model.endpoint(5, base=True)
        assert model.budget(SHORT, a, b).clear is clear, top


def test_a_mast_is_read_from_the_endpoints_base_bit():
    model = LinkModel(heights(6, 4), budget_preset(), Streams(0), base_antenna=2.5)
    for cell in (10, 12, 13):  # codes 21, 25, 27: bit 1 clear, clear, set
        assert model._antenna(model.endpoint(cell, base=True))[2] == 2.5
        assert model._antenna(model.endpoint(cell))[2] == link.ROVER_ANTENNA


def test_range_only_radios_have_no_link_model_and_odd_names_are_refused():
    assert link.link_model(heights(4, 4), "paper", Streams(0)) is None
    assert isinstance(link.link_model(heights(4, 4), "ray", Streams(0)), LinkModel)
    for bad in ([1], {"uhf": 1}, None):
        with pytest.raises(InputError) as exc:
            preset(bad)
        assert exc.value.field == "radio"


# -------------------------------------------------------------------------- heights, figure
def test_radio_heights_are_the_physics_bodys_and_cached_by_content():
    from marsbullet.terrain.heightfield import HeightfieldConfig, build_heightfield
    from marsbullet.terrain.maps import generate_rugged

    config = HeightfieldConfig(cell_size=2.0)
    a = generate_rugged(Streams(1), width=12, height=10)
    b = generate_rugged(Streams(2), width=12, height=10)
    ha = link.radio_heightfield(a, config)
    assert np.array_equal(ha.heights, build_heightfield(a, config).heights)
    assert link.radio_heightfield(a, config) is ha  # built once
    hb = link.radio_heightfield(b, config)  # same name and size, other content: not a hit
    assert not np.array_equal(hb.heights, ha.heights)
    assert link.radio_heightfield(a, HeightfieldConfig(cell_size=1.0)) is not ha


def test_the_link_figure_draws(tmp_path):
    from marsbullet.terrain import link_figure
    from marsbullet.terrain.maps import generate_rugged

    terrain = generate_rugged(Streams(3), width=14, height=12)
    maps = link_figure.compute(terrain, 2.0)
    assert maps["ray"]["clear"].shape == terrain.shape
    text = link_figure.report(terrain, maps)
    assert "uhf_long" in text and "wifi_short" in text
    link_figure.draw(terrain, maps, 2.0, tmp_path / "margin.png")
    assert (tmp_path / "margin.png").stat().st_size > 10_000
