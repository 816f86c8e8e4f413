"""One radio link model for both bodies: link budget, terrain diffraction, shadowing, throughput.

The grid body and the physics body ask the same :class:`LinkModel` whether a link between two
cells is up, from the same heights (:func:`radio_heightfield` builds exactly the heightfield the
physics body drives on), so a paired grid-vs-physics comparison no longer mixes kinematics with a
change of radio. No PyBullet here. docs/radio.md has the model, the presets' numbers and sources.

For one radio between antennas at cell centres ``a`` and ``b`` (ground height + antenna height)::

    path loss      L(d) = L0 + 10 n log10(d / d0)             log-distance (free space: n = 2)
    diffraction    Deygout over the terrain profile, each edge ITU-R P.526's knife edge
                   J(v) = 6.9 + 20 log10(sqrt((v - 0.1)^2 + 1) + v - 0.1)  for v > -0.78, else 0
    shadowing      X = sigma * z, z ~ N(0, 1) drawn once per unordered pair of endpoints
    received       P_rx = P_tx + G_tx + G_rx - L(d) - J - X                        [dBm]
    noise          N = -174 dBm/Hz + 10 log10(B) + NF
    bits           Eb/N0 = SNR + 10 log10(B / R);  BER = erfc(sqrt(Eb/N0)) / 2   (BPSK, QPSK)
    packets        PER = 1 - (1 - BER)^bits;  up iff PER <= max_per (margin >= 0)
    throughput     R * (1 - PER) while up, else 0                                  [bit/s]

The log-distance form is the DARPA SubT virtual comms model's (``L0 + 10 n log10(d)`` with
log-normal shadowing; subt ``log_normal_range``, gz-sim ``RFComms``: L0 = 40 dB at 1 m, n = 2.5,
sigma = 10 dB), with a link budget and the terrain on top. Mars curvature is included (the
profile is lowered by d1 d2 / 2R, R = 3389.5 km, no atmospheric bending): 0.15 m at the middle
of a 2 km path, 3 mm across the 283 m diagonal of the canonical map at 2 m cells.

Everything is cached per unordered pair of endpoints (a cell, and whether the antenna is the
base station's mast): the profile is read once, both radios' budgets come from it, and a check
after that is one dict lookup.
"""

from __future__ import annotations

import hashlib
import math
import zlib
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Literal

import numpy as np

from marsbullet.core.errors import InputError
from marsbullet.core.seeding import Streams
from marsbullet.terrain.heightfield import Heightfield, HeightfieldConfig, build_heightfield
from marsbullet.terrain.maps import TerrainMap

C = 299_792_458.0  # [m/s]
MARS_RADIUS = 3_389_500.0  # [m] mean radius
THERMAL_NOISE = -174.0  # [dBm/Hz] kT at 290 K
V_MIN = -0.78  # ITU-R P.526: below this the knife edge costs nothing
DEYGOUT_DEPTH = 2  # main edge + the main edge of each sub-path: at most 3 edges
# Antenna heights above the ground [m], the URDFs' (tests/physics checks them against PyBullet)
ROVER_ANTENNA = 0.5
BASE_ANTENNA = 1.0
SHORT, LONG = 0, 1  # radio index: the short-range data link, the long-range request link
_SHADOW_KEY = zlib.crc32(b"shadowing")  # sub-stream of the run's "radio" stream


# -------------------------------------------------------------------------- closed forms
def free_space_loss(distance: float, frequency: float) -> float:
    """Free-space path loss [dB]: 20 log10(4 pi d f / c)."""
    return 20.0 * math.log10(4.0 * math.pi * distance * frequency / C)


def knife_edge_loss(v: float) -> float:
    """ITU-R P.526 single knife-edge diffraction loss J(v) [dB] (0 for v <= -0.78)."""
    if v <= V_MIN:
        return 0.0
    w = v - 0.1
    return 6.9 + 20.0 * math.log10(math.sqrt(w * w + 1.0) + w)


def fresnel_v(h: float, d1: float, d2: float, wavelength: float) -> float:
    """Fresnel-Kirchhoff parameter of an edge ``h`` metres above the line of sight, ``d1`` and
    ``d2`` metres from the two ends: v = h sqrt(2 (d1 + d2) / (lambda d1 d2))."""
    return h * math.sqrt(2.0 * (d1 + d2) / (wavelength * d1 * d2))


def deygout_loss(
    s: np.ndarray,
    z: np.ndarray,
    s0: float,
    z0: float,
    s1: float,
    z1: float,
    wavelength: float,
    depth: int = DEYGOUT_DEPTH,
) -> float:
    """Diffraction loss [dB] of the path from (s0, z0) to (s1, z1) over profile samples
    (``s``: distance along the path, strictly between s0 and s1; ``z``: terrain height).

    Deygout: the sample with the largest v is the main edge, J(v) its loss, and the two
    sub-paths (end to edge, edge to end) are treated the same way, ``depth`` levels in all.
    Sub-paths are searched only behind an edge that blocks the line of sight (v > 0): on a
    densely sampled profile the ground next to a grazing edge would otherwise count as further
    edges at v ~ 0, 6 dB each (Deygout's known over-estimate); a clear path pays its ground
    clearance once, as one edge."""
    if depth < 1 or s.size == 0:
        return 0.0
    span = s1 - s0
    d1 = s - s0
    d2 = s1 - s
    h = z - (z0 + (z1 - z0) * (d1 / span))
    v = h * np.sqrt((2.0 * span / wavelength) / (d1 * d2))
    k = int(np.argmax(v))
    vk = float(v[k])
    if vk <= V_MIN:
        return 0.0
    loss = knife_edge_loss(vk)
    if depth > 1 and vk > 0.0:
        sk, zk = float(s[k]), float(z[k])
        loss += deygout_loss(s[:k], z[:k], s0, z0, sk, zk, wavelength, depth - 1)
        loss += deygout_loss(s[k + 1 :], z[k + 1 :], sk, zk, s1, z1, wavelength, depth - 1)
    return loss


def bit_error_rate(ebn0_db: float) -> float:
    """BPSK (and Gray-coded QPSK) bit error rate erfc(sqrt(Eb/N0)) / 2 in AWGN, uncoded."""
    return 0.5 * math.erfc(math.sqrt(10.0 ** (ebn0_db / 10.0)))


def packet_error_rate(ebn0_db: float, bits: int) -> float:
    """1 - (1 - BER)^bits: a packet is lost if any of its bits is."""
    ber = bit_error_rate(ebn0_db)
    return 1.0 if ber >= 1.0 else -math.expm1(bits * math.log1p(-ber))


def required_ebn0(bits: int, max_per: float) -> float:
    """Eb/N0 [dB] at which the packet error rate is ``max_per`` (bisection; PER falls with
    Eb/N0)."""
    lo, hi = -10.0, 30.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if packet_error_rate(mid, bits) > max_per:
            lo = mid
        else:
            hi = mid
    return hi


def dbm(watts: float, field_name: str = "radio_power") -> float:
    """Watts -> dBm; InputError naming ``field_name`` unless a positive finite power."""
    if isinstance(watts, bool) or not (isinstance(watts, (int, float)) and math.isfinite(watts)):
        raise InputError(field_name, f"must be a finite power in W, got {watts!r}")
    if watts <= 0:
        raise InputError(field_name, f"must be > 0 W, got {watts:g}")
    return 10.0 * math.log10(watts * 1000.0)


# -------------------------------------------------------------------------- radios, presets
@dataclass(frozen=True)
class Radio:
    """One radio's link budget (both ends alike). ``l0=None``: free space at ``d0``."""

    name: str
    frequency: float  # [Hz]
    tx_power: float  # [dBm]
    tx_gain: float  # [dBi]
    rx_gain: float  # [dBi]
    bandwidth: float  # [Hz] receiver noise bandwidth
    noise_figure: float  # [dB]
    bit_rate: float  # [bit/s]
    exponent: float  # path-loss exponent n
    sigma: float  # [dB] log-normal shadowing standard deviation
    d0: float = 1.0  # [m] reference distance
    l0: float | None = None  # [dB] loss at d0
    packet_bytes: int = 1024
    max_per: float = 0.1  # the link counts as up while the packet error rate is at most this

    def __post_init__(self) -> None:
        def bad(name: str, message: str) -> InputError:
            return InputError(f"radio.{self.name}.{name}", message)

        for name in ("frequency", "bandwidth", "bit_rate", "exponent", "d0"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise bad(name, f"must be a positive number, got {value}")
        for name in ("tx_power", "tx_gain", "rx_gain", "noise_figure", "sigma"):
            if not math.isfinite(getattr(self, name)):
                raise bad(name, "must be finite")
        if self.noise_figure < 0:
            raise bad("noise_figure", f"must be >= 0 dB, got {self.noise_figure}")
        if self.sigma < 0:
            raise bad("sigma", f"must be >= 0 dB, got {self.sigma}")
        if self.l0 is not None and not math.isfinite(self.l0):
            raise bad("l0", "must be finite (or None: free space at d0)")
        if isinstance(self.packet_bytes, bool) or not (
            isinstance(self.packet_bytes, int) and self.packet_bytes >= 1
        ):
            raise bad("packet_bytes", f"must be a positive integer, got {self.packet_bytes!r}")
        if not 0.0 < self.max_per < 1.0:
            raise bad("max_per", f"must be in (0, 1), got {self.max_per}")

    @property
    def wavelength(self) -> float:
        return C / self.frequency

    @property
    def reference_loss(self) -> float:
        """L0 [dB] at d0."""
        return free_space_loss(self.d0, self.frequency) if self.l0 is None else self.l0

    def path_loss(self, distance: float) -> float:
        """Log-distance loss [dB]; distances below d0 count as d0."""
        d = max(distance, self.d0)
        return self.reference_loss + 10.0 * self.exponent * math.log10(d / self.d0)

    @cached_property
    def noise_floor(self) -> float:
        """[dBm] thermal noise in the bandwidth plus the noise figure."""
        return THERMAL_NOISE + 10.0 * math.log10(self.bandwidth) + self.noise_figure

    @cached_property
    def required_snr(self) -> float:
        """SNR [dB] in the bandwidth at which PER = max_per."""
        return required_ebn0(8 * self.packet_bytes, self.max_per) - 10.0 * math.log10(
            self.bandwidth / self.bit_rate
        )

    @cached_property
    def sensitivity(self) -> float:
        """[dBm] the received power at which PER = max_per."""
        return self.noise_floor + self.required_snr

    def max_loss(self) -> float:
        """Largest total loss [dB] the link survives (without shadowing)."""
        return self.tx_power + self.tx_gain + self.rx_gain - self.sensitivity

    def range_free(self, extra_loss: float = 0.0) -> float:
        """Distance [m] at which the log-distance loss plus ``extra_loss`` uses up the budget."""
        excess = self.max_loss() - extra_loss - self.reference_loss
        return self.d0 * 10.0 ** (excess / (10.0 * self.exponent))


Kind = Literal["range", "ray", "budget"]


@dataclass(frozen=True)
class Preset:
    """A named radio: ``range`` (range only), ``ray`` (range and one clear ray between the
    antennas) or ``budget`` (range and the link budget, with ``short`` and ``long`` radios)."""

    name: str
    kind: Kind
    short: Radio | None = None
    long: Radio | None = None
    source: str = ""

    def __post_init__(self) -> None:
        if self.kind == "budget" and (self.short is None or self.long is None):
            raise InputError("radio", f"preset {self.name!r}: a link budget needs both radios")

    def with_power(self, watts: float | None) -> Preset:
        """Both radios at ``watts`` of transmit power (None: as they are)."""
        if watts is None:
            return self
        p = dbm(watts)
        if self.kind != "budget":
            raise InputError(
                "radio_power", f"radio {self.name!r} has no link budget: use uhf or wifi"
            )
        return replace(
            self, short=replace(self.short, tx_power=p), long=replace(self.long, tx_power=p)
        )


def _plane_earth_exponent(frequency: float, ground_loss: float) -> float:
    """n such that the log-distance loss from free space at 1 m, plus the ``ground_loss`` the
    knife edge gives flat ground at 1 km, equals the two-ray plane-earth loss at 1 km between
    two 0.5 m rover antennas: 40 log10(d) - 20 log10(h1 h2) = 132.0 dB (tests check it)."""
    plane_earth = 40.0 * 3.0 - 20.0 * math.log10(ROVER_ANTENNA * ROVER_ANTENNA)
    return (plane_earth - ground_loss - free_space_loss(1.0, frequency)) / 30.0


UHF_FREQUENCY = 401e6  # [Hz] CCSDS Proximity-1 return band, 390-405 MHz
WIFI_FREQUENCY = 2.437e9  # [Hz] IEEE 802.11 channel 6
SHADOWING = 4.0  # [dB] 3GPP TR 38.901 rural macro (RMa), line of sight
# knife-edge loss of flat ground at mid-path of 1 km (v = -0.5 sqrt(8 / (lambda 1000 m)))
_UHF_GROUND = knife_edge_loss(-0.5 * math.sqrt(8.0 / (C / UHF_FREQUENCY * 1000.0)))
_WIFI_GROUND = knife_edge_loss(-0.5 * math.sqrt(8.0 / (C / WIFI_FREQUENCY * 1000.0)))
UHF_EXPONENT = _plane_earth_exponent(UHF_FREQUENCY, _UHF_GROUND)
WIFI_EXPONENT = _plane_earth_exponent(WIFI_FREQUENCY, _WIFI_GROUND)

_UHF = {
    "frequency": UHF_FREQUENCY,
    "tx_power": dbm(5.0),  # Electra's 5 W UHF transmitter (MRO)
    "tx_gain": 0.0,  # omnidirectional whip / helix toward the horizon
    "rx_gain": 0.0,
    "noise_figure": 4.0,
    "exponent": UHF_EXPONENT,
    "sigma": SHADOWING,
}
_WIFI = {
    "frequency": WIFI_FREQUENCY,
    "tx_power": 20.0,  # 100 mW, a common 802.11 radio's output
    "tx_gain": 2.0,  # dipoles
    "rx_gain": 2.0,
    "noise_figure": 6.0,
    "exponent": WIFI_EXPONENT,
    "sigma": SHADOWING,
}

#: The presets (docs/radio.md: numbers and sources).
PRESETS: dict[str, Preset] = {
    "paper": Preset("paper", "range", source="Zijlstra, Aplin & Hunt 2024: distance links"),
    "ray": Preset("ray", "ray", source="one ray between the antennas, blocked by any terrain"),
    "uhf": Preset(
        "uhf",
        "budget",
        # Proximity-1 data rates (1 - 2048 kbit/s): 256 kbit/s data, 8 kbit/s requests; BPSK,
        # noise bandwidth = symbol rate
        short=Radio("short", bandwidth=256e3, bit_rate=256e3, **_UHF),
        long=Radio("long", bandwidth=8e3, bit_rate=8e3, **_UHF),
        source="Electra-class UHF proximity link (Edwards et al. 2003), CCSDS 211.1 Proximity-1",
    ),
    "wifi": Preset(
        "wifi",
        "budget",
        # 802.11: 6 Mbit/s OFDM in 20 MHz for data, 1 Mbit/s DSSS in 22 MHz for requests
        short=Radio("short", bandwidth=20e6, bit_rate=6e6, **_WIFI),
        long=Radio("long", bandwidth=22e6, bit_rate=1e6, **_WIFI),
        source="IEEE 802.11 at 2.4 GHz, lowest OFDM and DSSS rates",
    ),
}


def preset(name: str, power: float | None = None) -> Preset:
    """The preset called ``name`` (InputError naming ``radio`` otherwise), at ``power`` W."""
    got = PRESETS.get(name) if isinstance(name, str) else None
    if got is None:
        raise InputError("radio", f"unknown radio {name!r}: use one of {', '.join(PRESETS)}")
    return got.with_power(power)


# -------------------------------------------------------------------------- heights
_HEIGHTS: OrderedDict[tuple, Heightfield] = OrderedDict()
_HEIGHTS_KEEP = 4  # heightfields kept per process (a sweep runs many runs on one map)


def radio_heightfield(terrain: TerrainMap, config: HeightfieldConfig) -> Heightfield:
    """``build_heightfield(terrain, config)``, the physics body's heights, cached per map
    content and config: building one costs ~0.2 s on the 100 x 100 map at 2 m cells, and a
    sweep's grid runs on one map would pay it every run."""
    digest = hashlib.blake2b(digest_size=16)
    for arr in (terrain.hazard, terrain.elevation):
        a = np.ascontiguousarray(arr)
        digest.update(f"{a.dtype}{a.shape}".encode())
        digest.update(a.tobytes())
    seed = terrain.meta.get("seed", 0) if isinstance(terrain.meta, dict) else 0
    key = (digest.hexdigest(), repr(seed), config)
    hf = _HEIGHTS.get(key)
    if hf is None:
        hf = build_heightfield(terrain, config)
        _HEIGHTS[key] = hf
        while len(_HEIGHTS) > _HEIGHTS_KEEP:
            _HEIGHTS.popitem(last=False)
    else:
        _HEIGHTS.move_to_end(key)
    return hf


# -------------------------------------------------------------------------- the model
_MASK = (1 << 64) - 1
_TO_UNIT = 2.0**-53


def _mix(x: int) -> int:
    """splitmix64's finaliser: a 64-bit integer -> a well-mixed 64-bit integer."""
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


@dataclass(frozen=True)
class LinkBudget:
    """One radio between two endpoints, as the model sees it (dB, dBm, m, bit/s)."""

    distance: float
    clear: bool  # the straight line between the antennas clears the terrain
    up: bool
    path_loss: float = 0.0
    diffraction: float = 0.0
    shadowing: float = 0.0
    rx_power: float = 0.0
    snr: float = 0.0
    margin: float = 0.0  # rx power - sensitivity; up iff >= 0
    per: float = 0.0
    throughput: float = 0.0


@dataclass
class LinkModel:
    """The link between two endpoints on ``heightfield`` under ``preset``.

    An endpoint is ``endpoint(cell, base)``: flat cell index ``y * width + x`` and whether the
    antenna is the base station's mast (1.0 m) or a rover's (0.5 m). Results are cached per
    unordered endpoint pair; shadowing is drawn per pair from the run's ``radio`` stream, so
    it does not depend on the order of the queries nor on the body asking."""

    heightfield: Heightfield
    preset: Preset
    streams: Streams
    rover_antenna: float = ROVER_ANTENNA
    base_antenna: float = BASE_ANTENNA
    depth: int = DEYGOUT_DEPTH
    _cache: dict[int, tuple[LinkBudget, LinkBudget]] = field(default_factory=dict, repr=False)
    # per radio: pair key -> up, the one lookup of a cached check (see ``ups``)
    _ups: tuple[dict[int, bool], dict[int, bool]] = field(
        default_factory=lambda: ({}, {}), repr=False
    )

    def __post_init__(self) -> None:
        if self.preset.kind == "range":
            raise InputError("radio", "the paper's range-only links need no link model")
        for name in ("rover_antenna", "base_antenna"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InputError(name, f"must be a height >= 0 m, got {value}")
        frame = self.heightfield.frame
        self.width = frame.width
        self._cells = frame.width * frame.height
        self._n = 2 * self._cells  # endpoint codes
        # profile spacing: half the vertex spacing, so a one-vertex ridge is never skipped
        self._step = 0.5 * self.heightfield.spacing
        self._flat = np.ascontiguousarray(self.heightfield.heights, dtype=np.float64).ravel()
        radios = (self.preset.short, self.preset.long)
        self._radios = radios if self.preset.kind == "budget" else ()
        state = self.streams.sequence("radio", _SHADOW_KEY).generate_state(2, np.uint64)
        self._shadow_key = (int(state[0]), int(state[1]))

    # endpoints
    def endpoint(self, cell: int, base: bool = False) -> int:
        return 2 * cell + (1 if base else 0)

    @property
    def codes(self) -> int:
        """Number of endpoint codes: a pair's key is ``lo * codes + hi``."""
        return self._n

    def _key(self, ea: int, eb: int) -> int:
        return ea * self._n + eb if ea <= eb else eb * self._n + ea

    def ups(self, radio: int) -> dict[int, bool]:
        """The cache of ``radio``'s decisions by pair key (a body's hot path reads it directly
        and calls :meth:`up` on a miss, which fills it)."""
        return self._ups[radio]

    def up(self, radio: int, ea: int, eb: int) -> bool:
        """Is ``radio`` (SHORT or LONG) up between endpoints ``ea`` and ``eb``?"""
        got = self._ups[radio].get(ea * self._n + eb if ea <= eb else eb * self._n + ea)
        if got is None:
            got = self._compute(ea, eb)[radio].up
        return got

    def budget(self, radio: int, ea: int, eb: int) -> LinkBudget:
        got = self._cache.get(self._key(ea, eb))
        if got is None:
            got = self._compute(ea, eb)
        return got[radio]

    def throughput(self, radio: int, ea: int, eb: int) -> float:
        """[bit/s] that ``radio`` carries between the endpoints right now."""
        return self.budget(radio, ea, eb).throughput

    # computing one pair
    def _antenna(self, e: int) -> tuple[float, float, float]:
        """World (x, y) of the endpoint's cell centre and its antenna height above ground."""
        cell = e >> 1
        if not 0 <= cell < self._cells:
            raise ValueError(f"cell {cell} is off the map")
        s = self.heightfield.frame.cell_size
        height = self.base_antenna if e & 1 else self.rover_antenna
        return ((cell % self.width + 0.5) * s, (cell // self.width + 0.5) * s, height)

    def profile(self, ea: int, eb: int) -> tuple[float, np.ndarray, np.ndarray, float, float]:
        """(distance, s, z, z_a, z_b): interior samples along the path (``s`` from ``a``,
        ``z`` terrain height lowered by Mars curvature) and the two antenna heights."""
        if ea > eb:  # one orientation per pair: the same numbers whichever end asks first
            ea, eb = eb, ea
        xa, ya, ha = self._antenna(ea)
        xb, yb, hb = self._antenna(eb)
        distance = math.hypot(xb - xa, yb - ya)
        n = max(1, math.ceil(distance / self._step))
        t = np.arange(n + 1, dtype=np.float64) / n
        ground = self._heights(xa + t * (xb - xa), ya + t * (yb - ya))
        s = t[1:-1] * distance
        z = ground[1:-1] - s * (distance - s) / (2.0 * MARS_RADIUS)
        return distance, s, z, float(ground[0]) + ha, float(ground[-1]) + hb

    def _heights(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear terrain height under world points: the heightfield's own interpolation
        (:meth:`Heightfield.height_at`, the surface PyBullet triangulates), in fewer numpy
        calls (the first check of a pair pays it)."""
        hf = self.heightfield
        rows, cols = hf.heights.shape
        u = x / hf.spacing - 0.5
        v = y / hf.spacing - 0.5
        np.clip(u, 0.0, cols - 1.0, out=u)
        np.clip(v, 0.0, rows - 1.0, out=v)
        i = np.minimum(u.astype(np.intp), max(cols - 2, 0))
        j = np.minimum(v.astype(np.intp), max(rows - 2, 0))
        fu = u - i
        fv = v - j
        flat = self._flat
        k = j * cols + i
        di = 1 if cols > 1 else 0
        dj = cols if rows > 1 else 0
        a, b = flat[k], flat[k + di]
        c, d = flat[k + dj], flat[k + dj + di]
        lo = a + fu * (b - a)
        hi = c + fu * (d - c)
        return lo + fv * (hi - lo)

    def _shadow(self, ea: int, eb: int) -> float:
        """z ~ N(0, 1) of this unordered pair: a counter-based draw (splitmix64 of the pair and
        a key from the run's radio stream, then Box-Muller), so it needs no generator state and
        costs a few microseconds, not a SeedSequence per pair."""
        lo, hi = (ea, eb) if ea <= eb else (eb, ea)
        k0, k1 = self._shadow_key
        h1 = _mix(k0 ^ _mix(lo ^ _mix(hi ^ k1)))
        h2 = _mix(h1 ^ k1)
        u1 = ((h1 >> 11) + 0.5) * _TO_UNIT
        u2 = (h2 >> 11) * _TO_UNIT
        return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)

    def _compute(self, ea: int, eb: int) -> tuple[LinkBudget, LinkBudget]:
        ea, eb = int(ea), int(eb)  # numpy integers too (the splitmix arithmetic is unbounded)
        distance, s, z, za, zb = self.profile(ea, eb)
        if s.size:
            los = za + (zb - za) * (s / distance)
            clear = bool(np.all(z < los))
        else:
            clear = True
        if self.preset.kind == "ray":
            same = LinkBudget(distance, clear, clear)
            got = (same, same)
        else:
            zs = self._shadow(ea, eb)
            loss_by_wavelength: dict[float, float] = {}
            out = []
            for radio in self._radios:
                lam = radio.wavelength
                if lam not in loss_by_wavelength:
                    loss_by_wavelength[lam] = deygout_loss(
                        s, z, 0.0, za, distance, zb, lam, self.depth
                    )
                out.append(_budget(radio, distance, clear, loss_by_wavelength[lam], zs))
            got = (out[0], out[1])
        key = self._key(ea, eb)
        self._cache[key] = got
        self._ups[SHORT][key] = got[SHORT].up
        self._ups[LONG][key] = got[LONG].up
        return got


def _budget(radio: Radio, distance: float, clear: bool, diffraction: float, z: float) -> LinkBudget:
    path = radio.path_loss(distance)
    shadow = radio.sigma * z
    rx = radio.tx_power + radio.tx_gain + radio.rx_gain - path - diffraction - shadow
    snr = rx - radio.noise_floor
    margin = rx - radio.sensitivity
    ebn0 = snr + 10.0 * math.log10(radio.bandwidth / radio.bit_rate)
    per = packet_error_rate(ebn0, 8 * radio.packet_bytes)
    up = margin >= 0.0
    return LinkBudget(
        distance=distance,
        clear=clear,
        up=up,
        path_loss=path,
        diffraction=diffraction,
        shadowing=shadow,
        rx_power=rx,
        snr=snr,
        margin=margin,
        per=per,
        throughput=radio.bit_rate * (1.0 - per) if up else 0.0,
    )


def link_model(
    heightfield: Heightfield, radio: str, streams: Streams, power: float | None = None
) -> LinkModel | None:
    """The model of preset ``radio`` (None for ``paper``: range-only links need none)."""
    p = preset(radio, power)
    return None if p.kind == "range" else LinkModel(heightfield, p, streams)


__all__ = [
    "BASE_ANTENNA",
    "LONG",
    "PRESETS",
    "ROVER_ANTENNA",
    "SHORT",
    "LinkBudget",
    "LinkModel",
    "Preset",
    "Radio",
    "deygout_loss",
    "free_space_loss",
    "knife_edge_loss",
    "link_model",
    "preset",
    "radio_heightfield",
]
