"""``marsbullet drive`` and the "drive" run command: records, determinism, bad input."""

import json
import subprocess
import sys

import pytest

from marsbullet.cli.main import main
from marsbullet.runs import run_by_name


def drive_json(argv, capfd):
    assert main(["drive", *argv, "--json"]) == 0
    out = capfd.readouterr().out
    assert out.count("\n") == 1  # one JSON object, nothing else on stdout
    return json.loads(out)


def test_drive_arrives_and_reports(capfd):
    rec = drive_json(["--start", "10,10", "--waypoints", "14,10;14,13"], capfd)
    (rover,) = rec["rovers"]
    assert rover["arrived"] and rover["status"] == "arrived" and rover["cell"] == [14, 13]
    assert rover["distance"] == pytest.approx(7.0, rel=0.1)
    # never faster than the 0.2 m/s limit, and not much slower on flat ground
    assert rover["distance"] / 0.2 <= 1.02 * rover["time"] < 1.5 * rover["distance"] / 0.2
    assert set(rec["timing"]) == {"wall_s", "cpu_s", "realtime_factor"}


def test_run_command_is_deterministic_apart_from_timing():
    params = {"map": "rugged", "starts": [[50, 50], [47, 50]], "waypoints": [[53, 52]]}
    a, b = run_by_name("drive", params, 2), run_by_name("drive", params, 2)
    a.pop("timing"), b.pop("timing")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--urdf", "nope.urdf"], "--urdf"),
        (["--control-period", "0.07"], "--control-period"),
        (["--start", "100,3"], "--start"),
        (["--start", "3"], "--start"),
        (["--max-speed", "5"], "--max-speed"),
        (["--waypoints", "1,2;oops"], "--waypoints"),
        (["--waypoints", "1,200"], "--waypoints"),
        (["--map", "missing.npz"], "--map"),
        (["--physics-dt", "-1"], "--physics-dt"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, flag, capfd):
    assert main(["drive", *argv]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"marsbullet drive: error: {flag}")


def test_bad_urdf_subprocess_one_line_no_pybullet_banner(tmp_path):
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='base'/></robot>")
    proc = subprocess.run(
        [sys.executable, "-m", "marsbullet.cli.main", "drive", "--urdf", str(bad)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "--urdf" in proc.stderr and "wheel" in proc.stderr


def test_run_command_with_a_dust_devil_reads_the_field():
    params = {
        "starts": [[10, 10]],
        "waypoints": [[14, 10]],
        "devil": {"x": 16.0, "y": 10.5, "strength": 25000.0},
    }
    (rover,) = run_by_name("drive", params, 0)["rovers"]
    assert rover["arrived"] and rover["mill_samples"] > 20 * 15  # 20 Hz over the drive
    # gain 2.5 x 25000 / r^2 at r ~ 2.3 m from the devil when it stops, saturating at 20 kV/m
    assert 5_000 < rover["mill_last"] <= 20_000.0
