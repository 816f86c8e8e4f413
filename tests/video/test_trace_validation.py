"""Every refusal of the trace reader, on a real trace damaged one field at a time, with its exact
message, and the bounds that are just inside (fast enough for the mutation run,
docs/testing.md). The bad-input table checks the same damage end to end through ``render``."""

from __future__ import annotations

import copy
import json
import zipfile

import numpy as np
import pytest

from marsbullet.core.errors import InputError
from marsbullet.video.trace import EVENT_KINDS, MAX_ROBOTS, load_trace, save_trace, validate_trace

SIDE = 2000  # terrain.maps.MAX_SIDE
T = "t.npz"


@pytest.fixture
def good(grid_trace):
    """The shared grid trace's header and arrays (2 robots, 12 x 12 cells), copies to damage."""
    _, tr = grid_trace
    return copy.deepcopy(tr.header), {k: v.copy() for k, v in tr.arrays.items()}


def _why(header, arrays) -> str:
    with pytest.raises(InputError) as err:
        validate_trace(T, header, arrays)
    assert err.value.field == "trace"
    prefix = f"{T} is not a valid marsbullet trace: "
    assert err.value.message.startswith(prefix), err.value.message
    return err.value.message.removeprefix(prefix)


def _set(a: np.ndarray, index, value) -> np.ndarray:
    a = a.copy()
    a[index] = value
    return a


HEADER = [
    ("mission", "walk", "header 'mission' must be explore or anomaly or drive, got 'walk'"),
    ("body", "boat", "header 'body' must be grid or physics, got 'boat'"),
    ("n_robots", 0, f"header 'n_robots' must be an integer in 1..{MAX_ROBOTS}, got 0"),
    ("n_robots", MAX_ROBOTS + 1,
     f"header 'n_robots' must be an integer in 1..{MAX_ROBOTS}, got {MAX_ROBOTS + 1}"),
    ("n_robots", True, f"header 'n_robots' must be an integer in 1..{MAX_ROBOTS}, got True"),
    ("shape", [12], f"header 'shape' must be [H, W], each 1..{SIDE}, got [12]"),
    ("shape", [12, 12, 1], f"header 'shape' must be [H, W], each 1..{SIDE}, got [12, 12, 1]"),
    ("shape", (12, 12), f"header 'shape' must be [H, W], each 1..{SIDE}, got (12, 12)"),
    ("shape", [0, 12], f"header 'shape' must be [H, W], each 1..{SIDE}, got [0, 12]"),
    ("shape", [12, SIDE + 1], f"header 'shape' must be [H, W], each 1..{SIDE}, got [12, 2001]"),
    ("shape", [12, 12.0], f"header 'shape' must be [H, W], each 1..{SIDE}, got [12, 12.0]"),
    ("units", "ft", "header 'units' must be cell or m, got 'ft'"),
    ("cell_size", 0, "header 'cell_size' must be a positive number, got 0"),
    ("cell_size", float("nan"), "header 'cell_size' must be a positive number, got nan"),
    ("cell_size", True, "header 'cell_size' must be a positive number, got True"),
    ("cell_size", "1", "header 'cell_size' must be a positive number, got '1'"),
    ("event_kinds", ["nope"], "header 'event_kinds' must be a list of event kinds, got ['nope']"),
    ("event_kinds", "exchange",
     "header 'event_kinds' must be a list of event kinds, got 'exchange'"),
]  # fmt: skip


@pytest.mark.parametrize(("key", "value", "why"), HEADER, ids=[f"{k}={v!r}" for k, v, _ in HEADER])
def test_a_bad_header_field_is_named_with_what_it_must_be(good, key, value, why):
    header, arrays = good
    header[key] = value
    assert _why(header, arrays) == why


def test_a_long_bad_value_is_cut_at_300_characters(good):
    header, arrays = good
    header["units"] = "x" * 1000
    assert _why(header, arrays) == f"header 'units' must be cell or m, got '{'x' * 1000}'"[:300]


def test_an_anomaly_trace_needs_its_devils(good):
    header, arrays = good
    header["mission"] = "anomaly"
    for field in (None, {"devils": 3}, {"devils": [1]}):
        header["field"] = field
        assert _why(header, arrays) == (
            f"header 'field' must be an object with a list of devils, got {field!r}"
        )
    header["field"] = {"devils": [{"x": 1.0}]}
    assert _why(header, arrays) == "no 'devil_pos' array"
    t, n = arrays["tick"].size, header["n_robots"]
    arrays["devil_pos"] = np.zeros((t, 2, 2), np.float32)  # two devils, the header has one
    assert _why(header, arrays) == f"'devil_pos' has shape {(t, 2, 2)}"
    arrays["devil_pos"] = np.zeros((t, 1, 2), np.float32)
    assert _why(header, arrays) == "no 'pred' array"
    arrays["pred"] = np.zeros((t, n, 3), np.float32)
    validate_trace(T, header, arrays)


def test_array_kinds_shapes_and_samples(good):
    header, arrays = good
    t, n, e = arrays["tick"].size, header["n_robots"], arrays["ev_kind"].size
    cases = [
        ({"tick": None}, "no 'tick' array"),
        ({"tick": arrays["tick"].astype(np.float32)}, "'tick' is float32 with 1 axes"),
        ({"tick": arrays["tick"][:, None]}, "'tick' is int32 with 2 axes"),
        ({"tick": arrays["tick"][:0]}, "it holds no samples"),
        ({"time": arrays["time"][:-1]}, f"'time' has shape {(t - 1,)}"),
        ({"pos": arrays["pos"][:, :, :2]}, f"'pos' has shape {(t, n, 2)}"),
        ({"yaw": arrays["yaw"][:, :1]}, f"'yaw' has shape {(t, 1)}"),
        ({"hazard": None}, "no 'hazard' array"),
        ({"hazard": arrays["hazard"][:, :5]}, "'hazard' has shape (12, 5)"),
        ({"hazard": arrays["hazard"].astype(np.float32)}, "'hazard' is float32 with 2 axes"),
        ({"ev_kind": arrays["ev_kind"][:-1]}, f"'ev_kind' has shape {(e - 1,)}"),
        ({"ev_value": np.zeros(e, np.int32)}, "'ev_value' is int32 with 1 axes"),
        ({"unique": None}, "no 'unique' array"),
        ({"mode": arrays["mode"][:, :1]}, f"'mode' has shape {(t, 1)}"),
        ({"seen_cell": arrays["seen_cell"][:-1]},
         f"'seen_cell' has shape {(arrays['seen_cell'].size - 1,)}"),
        ({"seen_tick": None}, "no 'seen_tick' array"),
    ]  # fmt: skip
    for change, why in cases:
        damaged = {**arrays, **change}
        damaged = {k: v for k, v in damaged.items() if v is not None}
        assert _why(header, damaged) == why, change


def test_times_must_be_finite_and_never_run_backwards(good):
    header, arrays = good
    for bad in (np.nan, np.inf):
        damaged = {**arrays, "time": _set(arrays["time"], 5, bad)}
        assert _why(header, damaged) == "'time' holds NaN or infinite values"
    damaged = {**arrays, "time": _set(arrays["time"], 3, -1.0)}
    assert _why(header, damaged) == "'time' runs backwards at sample 3"
    damaged = {**arrays, "tick": _set(arrays["tick"], 4, 0)}
    assert _why(header, damaged) == "'tick' runs backwards at sample 4"
    still = {**arrays, "tick": _set(arrays["tick"], 2, arrays["tick"][1])}  # a repeat is not
    validate_trace(T, header, still)


def test_positions_and_angles_stay_near_the_map(good):
    header, arrays = good
    reach = 10.0 * 12 * 1.0 + 100.0
    cases = [
        ("pos", (1, 0, 0), np.nan, "'pos' holds NaN or infinite values"),
        ("pos", (1, 0, 1), -np.inf, "'pos' holds NaN or infinite values"),
        ("pos", (1, 0, 0), reach + 1, "'pos' holds values far outside the map"),
        ("pos", (1, 1, 1), -(reach + 1), "'pos' holds values far outside the map"),
        ("pos", (1, 0, 2), 2e6, "'pos' holds values far outside the map"),
        ("yaw", (1, 0), np.inf, "'yaw' holds NaN or infinite values"),
    ]
    for name, index, value, why in cases:
        assert _why(header, {**arrays, name: _set(arrays[name], index, value)}) == why, index
    yaw = arrays["yaw"].astype(np.float32)
    assert _why(header, {**arrays, "yaw": _set(yaw, (0, 0), 2e6)}) == (
        "'yaw' holds values far outside the map"
    )
    inside = {**arrays, "pos": _set(_set(arrays["pos"], (1, 0, 0), reach), (1, 0, 2), -1e6)}
    validate_trace(T, header, {**inside, "yaw": _set(yaw, (0, 0), 1e6)})


def test_orientations_and_heights_when_a_trace_has_them(good):
    header, arrays = good
    t, n = arrays["tick"].size, header["n_robots"]
    quat = np.zeros((t, n, 4), np.float16)
    validate_trace(T, header, {**arrays, "quat": _set(quat, (0, 0, 3), 2.0)})
    assert _why(header, {**arrays, "quat": _set(quat, (0, 0, 3), 2.5)}) == (
        "'quat' holds values far outside the map"
    )
    assert _why(header, {**arrays, "quat": quat[:, :, :3]}) == f"'quat' has shape {(t, n, 3)}"
    header["body"] = "physics"
    assert _why(header, arrays) == "no 'heights' array"
    validate_trace(T, header, {**arrays, "heights": np.zeros((12, 12), np.float16)})


INDICES = [
    # (array, lowest allowed, one past the highest): the grid trace has 2 robots, 12 x 12 cells
    ("ev_kind", 0, len(EVENT_KINDS)),
    ("ev_robot", 0, 2),
    ("ev_partner", -2, 2),
    ("ev_cell", -1, 144),
    ("mode", 0, 6),
    ("target", -1, 144),
    ("seen_robot", 0, 2),
    ("seen_cell", 0, 144),
]


@pytest.mark.parametrize(("name", "lo", "hi"), INDICES, ids=[i[0] for i in INDICES])
def test_indices_in_range_and_their_bounds_just_inside(good, name, lo, hi):
    header, arrays = good
    a = arrays[name].astype(np.int32)
    index = (0,) * a.ndim
    validate_trace(T, header, {**arrays, name: _set(_set(a, index, lo), (-1,) * a.ndim, hi - 1)})
    for bad in (lo - 1, hi):
        assert _why(header, {**arrays, name: _set(a, index, bad)}) == (
            f"{name!r} holds values outside {lo}..{hi - 1}"
        )


def test_the_modes_a_trace_lists_bound_its_mode_numbers(good):
    header, arrays = good
    header["modes"] = ["explore", "to_base"]  # an older trace's shorter list
    mode = _set(arrays["mode"], (0, 0), 2)
    assert _why(header, {**arrays, "mode": mode}) == "'mode' holds values outside 0..1"
    header["modes"] = "not a list"  # then the current list bounds them
    validate_trace(T, header, {**arrays, "mode": _set(arrays["mode"], (0, 0), 5)})


def _file_refused(path, message: str) -> None:
    with pytest.raises(InputError) as err:
        load_trace(path)
    assert (err.value.field, err.value.message) == ("trace", message)


def test_load_trace_checks_format_version_and_header_bytes(good, tmp_path):
    header, arrays = good
    path = tmp_path / "t.npz"
    save_trace(path, {**header, "version": 0}, arrays)
    load_trace(path)
    save_trace(path, {k: v for k, v in header.items() if k != "version"}, arrays)
    load_trace(path)  # no version: an early trace
    for version in (2, "1", True):
        save_trace(path, {**header, "version": version}, arrays)
        _file_refused(path, f"{path} has trace version {version!r} > 1")
    save_trace(path, {**header, "format": "other"}, arrays)
    _file_refused(path, f"{path} is not a marsbullet trace")
    bad = f"{path} is not a valid marsbullet trace: "
    for blob, why in (
        (np.frombuffer(json.dumps(header).encode(), np.uint8).astype(np.int16), "not JSON bytes"),
        (np.frombuffer(json.dumps(header).encode(), np.uint8)[None, :], "not JSON bytes"),
        (np.frombuffer(b"\xff{", np.uint8), "not UTF-8 text"),
        (np.frombuffer(b"[1, 2]", np.uint8), "not a JSON object"),
        (np.frombuffer(b"{nope", np.uint8), "not JSON (Expecting property name enclosed in "
                                             "double quotes: line 1 column 2 (char 1))"),
    ):  # fmt: skip
        with open(path, "wb") as fh:
            np.savez(fh, header=blob, **arrays)
        _file_refused(path, f"{bad}the header is {why}")
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("a.npy", b"")
    _file_refused(path, f"{bad}no header")
    path.write_bytes(b"not a zip")
    _file_refused(path, f"{bad}not a .npz (zip) file (File is not a zip file)")
