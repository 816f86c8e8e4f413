"""Bad input, as a new user would type it, on every command and in the sweep file.

Every row must exit 2 with one stderr line that names the option (or sweep-file key) and holds
no traceback. Rows run in-process (``main(argv)``) and fail before any simulation; the few rows
whose danger is time or memory run in a subprocess under a 2 GB address-space limit and must
fail within seconds.
"""

from __future__ import annotations

import io
import json
import os
import resource
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from marsbullet.cli.main import main
from marsbullet.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[2]
PKG = Path(__import__("marsbullet").__file__).resolve().parent  # the package being tested

SWEEPS = {
    "nomap": 'command = "explore"\n[grid]\nmap = ["random", "nope/missing.npy"]\n',
    "bigmapfile": 'command = "explore"\n[fixed]\nmap = "{tmp}/big.npy"\n',
    "blockedmap": 'command = "explore"\n[grid]\nmap = ["rugged", "{tmp}/blocked.npy"]\n',
    "bigsize": 'command = "explore"\n[fixed]\nmap = "random"\nsize = [20000, 20000]\n',
    "boolrobots": 'command = "explore"\n[grid]\nrobots = [true]\n',
    "boolsize": 'command = "explore"\n[fixed]\nmap = "random"\nsize = [true, 16]\n',
    "cellsize": 'command = "explore"\n[fixed]\nbody = "physics"\ncell_size = 0.1\n',
    "hugecell": 'command = "explore"\n[[cases]]\nbody = "physics"\ncell_size = 60.0\n',
    "offwaypoint": 'command = "drive"\n[grid]\nwaypoints = [[[10, 10]], [[500, 500]]]\n',
    "offstart": 'command = "drive"\n[fixed]\nstarts = [[500, 5]]\n',
    "drivegui": 'command = "drive"\n[fixed]\ngui = true\n',
    "badfault": 'command = "explore"\n[fixed]\nfaults = ["lose:9@3"]\n',
    "badfault2": 'command = "explore"\n[grid]\nfaults = [["dropout:2"]]\n',
    "nanfixed": 'command = "anomaly"\n[fixed]\nstrength = nan\n',
    "infgrid": 'command = "anomaly"\n[grid]\nmoving = [0.0, inf]\n',
    "nantimeout": 'command = "explore"\ntimeout = nan\n',
    "inftimeout": 'command = "explore"\ntimeout = inf\n',
    "manyseeds": 'command = "explore"\nseeds = 100000000\n',
    "manycount": 'command = "explore"\nseeds = {{start = 0, count = 100000000}}\n',
    "manygrid": 'command = "explore"\nseeds = 1000\n[grid]\nrobots = [1, 2, 3, 4, 5]\n'
    "connection_time = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, "
    "14.0, 15.0, 16.0, 17.0, 18.0, 19.0, 20.0, 21.0]\n",
    "unknownkey": 'command = "explore"\n[fixed]\nrobotz = 2\n',
    "anomalymap": 'command = "anomaly"\n[fixed]\nmap = "{tmp}/blocked.npy"\n',
    "devilout": 'command = "anomaly"\n[fixed]\ndevil_list = [{{x = 5000.0, y = 3.0}}]\n',
    "ok": 'command = "explore"\n[fixed]\nmap = "random"\nsize = [16, 16]\n',
    "deep": 'command = "explore"\n[fixed]\nstarts = ' + "[" * 5000 + "]" * 5000 + "\n",
    "escape": 'name = "\\u001b[2J\\u001b[31mred"\ncommand = "explore"\n',
    "bigseed": 'command = "explore"\nseeds = [9223372036854775808]\n',
    "bigstart": 'command = "explore"\nseeds = {{start = 9223372036854775807, count = 2}}\n',
    "minuszero": 'command = "anomaly"\n[grid]\nmoving = [0.0, -0.0]\n',
    "costs": 'command = "explore"\n[fixed]\nhazard_costs = [1e308, 1.0, 1.0, 1.0]\n',
    "losetwice": 'command = "explore"\n[fixed]\nfaults = ["lose:0@3", "lose:0@9"]\n',
    "textmap": 'command = "explore"\n[fixed]\nmap = "{tmp}/text.npy"\n',
    "bombmap": 'command = "explore"\n[fixed]\nmap = "{tmp}/bomb.npz"\n',
    "unionsight": 'command = "explore"\n[fixed]\nradio_line_of_sight = "Data"\n',
    "noopmeeting": 'command = "explore"\n[fixed]\nstrategy = "none"\nmeeting = "link"\n',
    "noopfidelity": 'command = "explore"\n[grid]\nfidelity = ["adaptive", "full"]\n',
}

# (argv with {tmp} for the fixture folder, what stderr must name)
ROWS = [
    # explore
    ("explore --connection-time nan", "--connection-time"),
    ("explore --connection-time inf", "--connection-time"),
    ("explore --sensing-radius nan", "--sensing-radius"),
    ("explore --short-range -inf", "--short-range"),
    ("explore --long-range inf", "--long-range"),
    ("explore --hazard-costs 1,nan,1,1", "--hazard-costs"),
    ("explore --cell-size nan", "--cell-size"),
    ("explore --map random --size 20000x20000", "--size"),
    ("explore --map random --size 3x100000", "--size"),
    ("explore --size 48x48", "--size"),
    ("explore --max-steps 100000000000000000000", "--max-steps"),
    ("explore --robots true", "--robots"),
    ("explore --map nope.npy", "--map"),
    ("explore --map {tmp}/big.npy", "--map"),
    ("explore --map {tmp}/blocked.npy", "--map"),
    ("explore --map {tmp}/centre.npy", "--map"),
    ("explore --map {tmp}/bad.npy", "--map"),
    ("explore --body physics --cell-size 0.1", "--cell-size"),
    ("explore --body physics --cell-size 60", "--cell-size"),
    ("explore --fault lose:9@3", "--fault"),
    ("explore --map random --size 16x16 --trace /proc/no/trace.npz", "--trace"),
    ("explore --map random --size 16x16 --trace {tmp}/file.txt/trace.npz", "--trace"),
    ("explore --map random --size 16x16 --trace {tmp}", "--trace"),
    ("explore --map random --size 16x16 --video /proc/no/video.mp4", "--video"),
    # anomaly
    ("anomaly --strength nan", "--strength"),
    ("anomaly --moving inf", "--moving"),
    ("anomaly --cap inf", "--cap"),
    ("anomaly --mill-sigma nan", "--mill-sigma"),
    ("anomaly --devil-list x=nan,y=3", "--devil-list"),
    ("anomaly --devil-list x=1e6,y=3", "--devil-list"),
    ("anomaly --width 100000", "--width"),
    ("anomaly --height 100000", "--height"),
    ("anomaly --steps 1000000000", "--steps"),
    ("anomaly --cell-size 1e300", "--cell-size"),
    ("anomaly --step-seconds 1e308", "--step-seconds"),
    ("anomaly --devil-margin 1000", "--devil-margin"),
    ("anomaly --map {tmp}/blocked.npy", "--map"),
    ("anomaly --map {tmp}/big.npy", "--map"),
    ("anomaly --body physics --cell-size 0.1", "--cell-size"),
    ("anomaly --body physics --cell-size 900", "--cell-size"),
    ("anomaly --steps 2 --trace /proc/no/trace.npz", "--trace"),
    # drive
    ("drive --timeout nan", "--timeout"),
    ("drive --timeout 1e12", "--timeout"),
    ("drive --settle 1e12", "--settle"),
    ("drive --cell-size 1e9", "--cell-size"),
    ("drive --cell-size 60", "--cell-size"),
    ("drive --waypoints 500,500", "--waypoints"),
    ("drive --waypoints nan,3", "--waypoints"),
    ("drive --starts 500,5", "--starts"),
    ("drive --map {tmp}/blocked.npy", "--start"),
    ("drive --map {tmp}/big.npy", "--map"),
    ("drive --max-speed 100", "--max-speed"),
    ("drive --physics-dt inf", "--physics-dt"),
    ("drive --control-period 0.021", "--control-period"),
    ("drive --gui", "--gui"),
    ("drive --trace {tmp}/file.txt/t.npz", "--trace"),
    # sweep: options
    ("sweep {tmp}/ok.toml --out {tmp}/s-nan --timeout nan", "--timeout"),
    ("sweep {tmp}/ok.toml --out {tmp}/s-inf --timeout inf", "--timeout"),
    ("sweep {tmp}/ok.toml --out {tmp}/s-w --workers -1", "--workers"),
    ("sweep {tmp}/ok.toml --out {tmp}/s-k --max-tasks-per-child 0", "--max-tasks-per-child"),
    ("sweep {tmp}/ok.toml --out {tmp}/s-s --scheduler tcp://x:1", "--scheduler"),
    ("sweep {tmp}/ok.toml --out /proc/no/store", "--out"),
    ("sweep {tmp}/ok.toml --out {tmp}/file.txt", "--out"),
    ("sweep {tmp}/ok.toml --out {tmp}/file.txt/store", "--out"),
    ("sweep {tmp}/missing.toml --out {tmp}/s-m", "missing.toml"),
    # sweep files: every run checked before the first starts
    ("sweep {tmp}/nomap.toml --out {tmp}/s1", "grid.map"),
    ("sweep {tmp}/bigmapfile.toml --out {tmp}/s2", "fixed.map"),
    ("sweep {tmp}/blockedmap.toml --out {tmp}/s3", "grid.map"),
    ("sweep {tmp}/bigsize.toml --out {tmp}/s4", "fixed.size"),
    ("sweep {tmp}/boolrobots.toml --out {tmp}/s5", "grid.robots"),
    ("sweep {tmp}/boolsize.toml --out {tmp}/s6", "fixed.size"),
    ("sweep {tmp}/cellsize.toml --out {tmp}/s7", "fixed.cell_size"),
    ("sweep {tmp}/hugecell.toml --out {tmp}/s8", "cases[0].cell_size"),
    ("sweep {tmp}/offwaypoint.toml --out {tmp}/s9", "grid.waypoints"),
    ("sweep {tmp}/offstart.toml --out {tmp}/s10", "fixed.starts"),
    ("sweep {tmp}/drivegui.toml --out {tmp}/s11", "fixed.gui"),
    ("sweep {tmp}/badfault.toml --out {tmp}/s12", "fixed.faults"),
    ("sweep {tmp}/badfault2.toml --out {tmp}/s13", "grid.faults"),
    ("sweep {tmp}/nanfixed.toml --out {tmp}/s14", "fixed.strength"),
    ("sweep {tmp}/infgrid.toml --out {tmp}/s15", "grid.moving"),
    ("sweep {tmp}/nantimeout.toml --out {tmp}/s16", "timeout"),
    ("sweep {tmp}/inftimeout.toml --out {tmp}/s17", "timeout"),
    ("sweep {tmp}/manyseeds.toml --out {tmp}/s18", "seeds"),
    ("sweep {tmp}/manycount.toml --out {tmp}/s19", "seeds.count"),
    ("sweep {tmp}/manygrid.toml --out {tmp}/s20", "grid"),
    ("sweep {tmp}/unknownkey.toml --out {tmp}/s21", "fixed.robotz"),
    ("sweep {tmp}/anomalymap.toml --out {tmp}/s22", "fixed.map"),
    ("sweep {tmp}/devilout.toml --out {tmp}/s23", "fixed.devil_list"),
    # report
    ("report {tmp}/store --x nothere --no-figures", "--x"),
    ("report {tmp}/store --hue nothere --no-figures", "--hue"),
    ("report {tmp}/store --x nothere", "--x"),
    ("report {tmp}/store --out /proc/no/report", "--out"),
    ("report {tmp}/store --out {tmp}/file.txt", "--out"),
    ("report {tmp}/nostore", "nostore"),
    ("report {tmp}/store_badtrace --html --out {tmp}/rep_bt", "trace"),
    # reproduce
    ("reproduce --seeds 100000000 --out {tmp}/r1", "--seeds"),
    ("reproduce anomaly --seeds 0 --out {tmp}/r2", "--seeds"),
    ("reproduce --workers 100000 --out {tmp}/r3", "--workers"),
    ("reproduce --workers 0 --out {tmp}/r4", "--workers"),
    ("reproduce --out /proc/no/results", "--out"),
    ("reproduce --out {tmp}/file.txt", "--out"),
    ("reproduce nostudy --out {tmp}/r5", "study"),
    ("reproduce validation --backend slurm --out {tmp}/r6", "--backend"),
    ("reproduce anomaly --docs README.md --out {tmp}/r7", "--docs"),
    ("reproduce validation --report-only --docs {tmp}/none.md --out {tmp}/r8", "--docs"),
    ("reproduce radio --quick --docs README.md --docs README.md --out {tmp}/r9", "--docs"),
    # render
    ("render {tmp}/trace.npz --out {tmp}/v.mp4 --fps nan", "--fps"),
    ("render {tmp}/trace.npz --out {tmp}/v.mp4 --fps inf", "--fps"),
    ("render {tmp}/trace.npz --out {tmp}/v.mp4 --fps 1e9", "--fps"),
    ("render {tmp}/trace.npz --out {tmp}/v.mp4 --speed nan", "--speed"),
    ("render {tmp}/trace.npz --out {tmp}/v.mp4 --speed 1e-300", "--speed"),
    ("render {tmp}/trace.npz --out {tmp}/v.mp4 --size 100000x100000", "--size"),
    ("render {tmp}/trace.npz --out {tmp}/v.mp4 --size 8x8", "--size"),
    ("render {tmp}/trace.npz --out /proc/no/v.mp4", "--out"),
    ("render {tmp}/trace.npz --out {tmp}/file.txt/v.mp4", "--out"),
    ("render {tmp}/file.txt --out {tmp}/v.mp4", "trace"),
    # outputs proven writable before the run
    ("explore --map random --size 16x16 --trace /dev/full", "--trace"),
    ("explore --map random --size 16x16 --video /dev/full", "--video"),
    ("explore --map random --size 16x16 --video {tmp}/v.avi", "--video"),
    ("explore --map random --size 16x16 --video {tmp}/v", "--video"),
    ("explore --map random --size 16x16 --trace {tmp}/fifo", "--trace"),
    ("explore --map random --size 16x16 --video {tmp}/fifo.mp4", "--video"),
    ("anomaly --steps 2 --video {tmp}/file.txt/v.mp4", "--video"),
    ("drive --video {tmp}/v.webm", "--video"),
    ("render {tmp}/trace.npz --out {tmp}/x.npz", "--out"),
    ("render {tmp}/trace.npz --out /dev/full", "--out"),
    ("sweep {tmp}/ok.toml --out {tmp}/kt --keep-traces", "--keep-traces"),
    ("sweep {tmp}/ok.toml --out {tmp}/fs", "--out"),
    ("sweep {tmp}/ok.toml --out {tmp}/fsrun", "--out"),
    # reproduce never writes over a user's files
    ("reproduce anomaly --seeds 1 --out {tmp}/userfiles", "--out"),
    ("reproduce --seeds 1 --out {tmp}/anomalyout", "--out"),
    # maps read bounded, and said what they are
    ("explore --map {tmp}/text.npy", "--map"),
    ("explore --map {tmp}/dir.npy", "--map"),
    ("explore --map {tmp}/fifo.npy", "--map"),
    ("explore --map {tmp}/bomb.npz", "--map"),
    ("explore --map {tmp}/nan.npz --body physics", "--map"),
    ("explore --map {tmp}/metaneg.npz --body physics", "--map"),
    ("explore --map {tmp}/metatext.npz --body physics", "--map"),
    ("explore --map {tmp}/metanull.npz --body physics", "--map"),
    ("drive --map {tmp}/nan.npz", "--map"),
    ("anomaly --map {tmp}/fifo.npy", "--map"),
    # non-finite or overflowing costs, physics steps without end, a robot lost twice
    ("explore --hazard-costs 1e308,1,1,1", "--hazard-costs"),
    ("explore --body physics --physics-hazard-costs 1,1e300,1,1", "--physics-hazard-costs"),
    ("explore --fault lose:0@3 --fault lose:0@9", "--fault"),
    ("drive --physics-dt 1e-9", "--physics-dt"),
    ("drive --physics-dt 0.001 --control-period 0.001 --timeout 86400", "--physics-dt"),
    ("drive --control-period 1e-9", "--control-period"),
    ("drive --control-period 1000", "--control-period"),
    ("explore --seed 9223372036854775808", "--seed"),
    # deep nesting
    ("anomaly --devil-list " + "[" * 5000 + "]" * 5000, "--devil-list"),
    ("anomaly --devil x=" + "[" * 5000, "--devil"),
    # every malformed trace
    ("render {tmp}/tr_trunc.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_corrupt.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_notutf8.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_notjson.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_notobject.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_deep.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_nopos.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_noheader.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_zero.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_empty.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_robots.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_hugepos.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_badmode.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_badshape.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_nantime.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/tr_nanpos.npz --out {tmp}/v.mp4", "'pos'"),
    ("render {tmp}/tr_farpos.npz --out {tmp}/v.mp4", "'pos'"),
    ("render {tmp}/tr_backtime.npz --out {tmp}/v.mp4", "backwards"),
    ("render {tmp}/tr_pickle.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp}/fifo.npz --out {tmp}/v.mp4", "trace"),
    ("render {tmp} --out {tmp}/v.mp4", "trace"),
    # sweep files
    ("sweep {tmp}/deep.toml --out {tmp}/s24", "deep.toml"),
    ("sweep {tmp}/escape.toml --out {tmp}/s25", "name"),
    ("sweep {tmp}/bigseed.toml --out {tmp}/s26", "seeds"),
    ("sweep {tmp}/bigstart.toml --out {tmp}/s27", "seeds.count"),
    ("sweep {tmp}/minuszero.toml --out {tmp}/s28", "grid"),
    ("sweep {tmp}/costs.toml --out {tmp}/s29", "fixed.hazard_costs"),
    ("sweep {tmp}/losetwice.toml --out {tmp}/s30", "fixed.faults"),
    ("sweep {tmp}/textmap.toml --out {tmp}/s31", "fixed.map"),
    ("sweep {tmp}/bombmap.toml --out {tmp}/s32", "fixed.map"),
    ("sweep {tmp}/fifo --out {tmp}/s33", "fifo"),
    ("sweep {tmp} --out {tmp}/s34", "sweep file"),
    # the cost-table calibration checks its flags before any trial
    ("calibrate --lanes 0", "--lanes"),
    ("calibrate --lanes x", "--lanes"),
    ("calibrate --lanes 100000", "--lanes"),
    ("calibrate --out /dev/full", "--out"),
    ("calibrate --out {tmp}", "--out"),
    ("calibrate --out {tmp}/file.txt/table.json", "--out"),
    ("calibrate --docs {tmp}/missing.md", "--docs"),
    ("calibrate --docs README.md", "--docs"),
    # report-only reads a folder of runs: damaged, empty or missing, refused before any work
    ("reproduce validation --report-only --out {tmp}/v_trunc", "runs.csv"),
    ("reproduce validation --report-only --out {tmp}/v_garbage", "line 6"),
    ("reproduce validation --report-only --out {tmp}/v_text", "column 'steps'"),
    ("reproduce validation --report-only --out {tmp}/v_header", "runs.csv"),
    ("reproduce validation --report-only --out {tmp}/v_summary", "summary.json"),
    ("reproduce validation --report-only --out {tmp}/userfiles", "--out"),
    ("reproduce validation --report-only --out {tmp}/v_none", "--out"),
    ("reproduce validation --report-only --out {tmp}/v_stores", "no finished runs"),
    ("reproduce validation --report-only --out {tmp}/v_ok --docs {tmp}/file.txt", "--docs"),
    ("reproduce validation --out {tmp}/v_ok --docs {tmp}/file.txt", "--docs"),
    # options that would change nothing are refused (as --radio-power with radio paper is)
    ("explore --data-unit 5", "--data-unit"),
    ("explore --meeting link --strategy base", "--meeting"),
    ("explore --meeting link --strategy none", "--meeting"),
    ("explore --fidelity full", "--fidelity"),
    ("explore --line-of-sight", "--line-of-sight"),
    ("sweep {tmp}/noopmeeting.toml --out {tmp}/s35", "fixed.meeting"),
    ("sweep {tmp}/noopfidelity.toml --out {tmp}/s36", "grid.fidelity"),
    # a union's errors name the field and its values, not pydantic's branch
    ("sweep {tmp}/unionsight.toml --out {tmp}/s37", "radio_line_of_sight: expected one of true"),
    # nothing is written inside the installed package, by any command
    ("calibrate --out {pkg}/assets/terrain/hazard_costs.json", "--out"),
    ("explore --map random --size 16x16 --trace {pkg}/trace.npz", "--trace"),
    ("explore --map random --size 16x16 --video {pkg}/v.mp4", "--video"),
    ("sweep {tmp}/ok.toml --out {pkg}/store", "--out"),
    ("report {tmp}/store --out {pkg}/report", "--out"),
    ("reproduce anomaly --seeds 1 --out {pkg}/results", "--out"),
    ("render {tmp}/trace.npz --out {pkg}/v.mp4", "--out"),
    # two outputs of one run, or an output and an input, naming one file
    ("explore --map random --size 16x16 --trace {tmp}/same.mp4 --video {tmp}/same.mp4", "--video"),
    ("explore --map {tmp}/okmap.npy --trace {tmp}/okmap.npy", "--trace"),
    ("anomaly --steps 2 --map {tmp}/okmap.npy --video {tmp}/okmap.npy", "--video"),
    ("render {tmp}/trace_as.mp4 --out {tmp}/trace_as.mp4", "--out"),
]


def _exit(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own errors
        return int(exc.code or 0)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory) -> Path:
    """Maps, sweep files, a trace and a one-run store, made once for the whole table."""
    d = tmp_path_factory.mktemp("badinput")
    np.save(d / "blocked.npy", np.full((8, 8), 5, np.uint8))
    centre = np.ones((9, 9), np.uint8)
    centre[4, 4] = 5
    np.save(d / "centre.npy", centre)
    np.save(d / "bad.npy", np.full((8, 8), 7, np.uint8))
    # a header saying 3000x3000: refused from the header, never read whole
    big = np.lib.format.open_memmap(d / "big.npy", "w+", np.uint8, (3000, 3000))
    del big
    (d / "file.txt").write_text("in the way\n")
    np.save(d / "okmap.npy", np.ones((40, 40), np.uint8))
    for name, text in SWEEPS.items():
        (d / f"{name}.toml").write_text(text.format(tmp=d))
    argv = ["explore", "--map", "random", "--size", "12x12", "--trace", str(d / "trace.npz")]
    assert main(argv) == 0
    (d / "trace_as.mp4").write_bytes((d / "trace.npz").read_bytes())
    make_issue_23_inputs(d)
    assert main(["sweep", str(d / "ok.toml"), "--out", str(d / "store"), "--workers", "0"]) == 0
    import shutil

    shutil.copytree(d / "store", d / "store_badtrace")  # a run's kept trace, damaged
    (d / "store_badtrace" / "traces").mkdir()
    key = load_sweep(d / "ok.toml").tasks[0].key
    (d / "store_badtrace" / "traces" / f"{key}.npz").write_bytes((d / "tr_trunc.npz").read_bytes())
    return d


def _npy_header(shape: tuple[int, ...], descr: str) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": descr, "fortran_order": False, "shape": shape}
    )
    return buf.getvalue()


def write_bomb(path: Path) -> None:
    """A ~1 MB .npz whose elevation inflates to ~920 MB: zeros compress 1000:1."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        with zf.open("hazard.npy", "w") as fh:
            fh.write(_npy_header((100, 100), "|u1") + b"\x01" * 10_000)
        with zf.open("elevation.npy", "w", force_zip64=True) as fh:
            fh.write(_npy_header((11_000, 11_000), "<f8"))
            zeros, size = b"\0" * (1 << 20), 11_000 * 11_000 * 8
            for _ in range(size >> 20):
                fh.write(zeros)
            fh.write(zeros[: size % (1 << 20)])


def _savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)


def make_issue_23_inputs(d: Path) -> None:
    """Maps, traces, folders and FIFOs that a careful user or a hostile input gives."""
    (d / "text.npy").write_text("1 1 1\n1 1 1\n")
    (d / "dir.npy").mkdir()
    for fifo in ("fifo", "fifo.npy", "fifo.npz", "fifo.mp4"):
        os.mkfifo(d / fifo)
    write_bomb(d / "bomb.npz")
    ones = np.ones((16, 16), np.uint8)
    elevation = np.zeros((16, 16))
    elevation[3, 3] = np.nan
    np.savez(d / "nan.npz", hazard=ones, elevation=elevation)
    for name, meta in (("metaneg", '{"seed": -1}'), ("metatext", '{"seed": "x"}'),
                       ("metanull", '{"seed": null}')):  # fmt: skip
        np.savez(d / f"{name}.npz", hazard=ones, meta=np.array(meta))
    # traces: one good trace, broken every way a file can be
    raw = (d / "trace.npz").read_bytes()
    data = dict(np.load(d / "trace.npz"))
    (d / "tr_trunc.npz").write_bytes(raw[: len(raw) // 2])
    damaged = bytearray(raw)
    damaged[len(raw) // 2 : len(raw) // 2 + 64] = b"\0" * 64
    (d / "tr_corrupt.npz").write_bytes(bytes(damaged))
    (d / "tr_empty.npz").write_bytes(b"")

    def header(obj: object) -> np.ndarray:
        return np.frombuffer(json.dumps(obj).encode(), np.uint8)

    good = json.loads(data["header"].tobytes())
    t = data["tick"].shape[0]
    variants = {
        "notutf8": {**data, "header": np.frombuffer(b"\xff\xfe{", np.uint8)},
        "notjson": {**data, "header": np.frombuffer(b"{nope", np.uint8)},
        "notobject": {**data, "header": header([1, 2])},
        "deep": {**data, "header": np.frombuffer(b"[" * 100_000 + b"]" * 100_000, np.uint8)},
        "nopos": {k: v for k, v in data.items() if k != "pos"},
        "noheader": {k: v for k, v in data.items() if k != "header"},
        "zero": {k: (v[:0] if v.ndim and v.shape[0] == t else v) for k, v in data.items()},
        "robots": {**data, "header": header({**good, "n_robots": 10**9})},
        "badmode": {**data, "mode": np.full_like(data["mode"], 100)},
        "badshape": {**data, "pos": data["pos"][:, :, :2]},
        "nantime": {**data, "time": np.full_like(data["time"], np.nan)},
        "nanpos": {**data, "pos": np.where(np.arange(t)[:, None, None] == 1, np.nan, data["pos"])},
        "farpos": {**data, "pos": data["pos"] + np.float32(1e30)},
        "backtime": {**data, "time": data["time"][::-1].copy()},
        "pickle": {**data, "pos": np.array([object()] * t, dtype=object)},
    }
    for name, arrays in variants.items():
        if name == "pickle":
            with open(d / f"tr_{name}.npz", "wb") as fh:
                np.savez(fh, **arrays)
        else:
            _savez(d / f"tr_{name}.npz", arrays)
    with zipfile.ZipFile(d / "tr_hugepos.npz", "w") as zf:
        for name, value in data.items():
            with zf.open(f"{name}.npy", "w") as fh:
                if name == "pos":  # a header claiming 10**9 samples, and no data behind it
                    fh.write(_npy_header((10**9, 3, 3), "<f4"))
                else:
                    np.lib.format.write_array(fh, value)
    # stores with a file where a folder belongs, and the other way round
    (d / "kt" / "runs").mkdir(parents=True)
    (d / "kt" / "traces").write_text("not a folder\n")
    (d / "fs" / "runs").mkdir(parents=True)
    (d / "fs" / "manifest.jsonl").mkdir()
    key = load_sweep(d / "ok.toml").tasks[0].key
    (d / "fsrun" / "runs" / key[:2] / f"{key}.json").mkdir(parents=True)
    # report-only folders: a good one, and its runs.csv damaged every way
    runs = (ROOT / "experiments" / "validation" / "reference_quick" / "runs.csv").read_text()
    lines = runs.splitlines(keepends=True)
    damaged = {
        "v_ok": runs,
        "v_trunc": "".join(lines[:10]) + lines[10][:20],
        "v_garbage": "".join(lines[:5]) + "garbage,line\n" + "".join(lines[6:]),
        "v_text": runs.replace(
            lines[3], lines[3].replace(",ok,completed,True,", ",ok,completed,True,x")
        ),
        "v_header": "sweep,body\n" + "".join(lines[1:]),
        "v_summary": runs,
    }
    for name, text in damaged.items():
        (d / name).mkdir()
        (d / name / "runs.csv").write_text(text)
    (d / "v_summary" / "summary.json").write_text("[1, 2")
    (d / "v_stores" / "stores" / "exploration").mkdir(parents=True)  # a study that ran nothing
    # folders reproduce must not write into
    (d / "userfiles").mkdir()
    (d / "userfiles" / "summary.json").write_text('{"mine": true}\n')
    (d / "anomalyout").mkdir()
    (d / "anomalyout" / ".marsbullet-study").write_text('{"study": "anomaly"}\n')


@pytest.mark.parametrize("row, option", ROWS, ids=[r for r, _ in ROWS])
def test_bad_input_exits_2_naming_the_option(row, option, tmp, capfd, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    argv = [a.format(tmp=tmp, pkg=PKG) for a in row.split()]
    user_files = sorted(p.name for p in (tmp / "userfiles").iterdir())
    capfd.readouterr()
    status = _exit(argv)
    err = capfd.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and option in lines[0], err
    assert "--Params" not in err and "vertex-spacing" not in err and "vertex_spacing" not in err
    assert sorted(p.name for p in (tmp / "userfiles").iterdir()) == user_files
    assert not list(tmp.glob("**/.*.tmp-*")) and not (tmp / "v.mp4").exists()


def test_the_table_covers_every_command_and_the_sweep_file():
    commands = {row.split()[0] for row, _ in ROWS}
    assert commands == {
        "explore", "anomaly", "drive", "sweep", "report", "reproduce", "render", "calibrate"
    }  # fmt: skip
    assert sum(".toml --out {tmp}/s" in row and "/ok.toml" not in row for row, _ in ROWS) >= 20
    assert len(ROWS) >= 60


def _store_files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_bad_sweep_input_never_touches_the_store(tmp, capfd):
    before = _store_files(tmp / "store")
    for name in ("nomap", "boolrobots", "offwaypoint", "manyseeds"):
        assert _exit(["sweep", str(tmp / f"{name}.toml"), "--out", str(tmp / "store")]) == 2
    assert _store_files(tmp / "store") == before
    for n in range(1, 24):  # the table's bad sweeps made no store either
        assert not (tmp / f"s{n}" / "manifest.jsonl").exists()
    capfd.readouterr()


def test_a_bad_later_sweep_keeps_the_runs_already_written(tmp_path, capfd):
    good = tmp_path / "good.toml"
    good.write_text(SWEEPS["ok"])
    store = tmp_path / "store"
    assert main(["sweep", str(good), "--out", str(store), "--workers", "0"]) == 0
    runs = sorted(p.name for p in (store / "runs").rglob("*.json"))
    assert runs
    # the same sweep grown by a run that cannot work: refused whole, the finished runs stay
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'command = "explore"\n[fixed]\nsize = [16, 16]\n[grid]\nmap = ["random", "gone.npy"]\n'
    )
    assert _exit(["sweep", str(bad), "--out", str(store), "--workers", "0"]) == 2
    assert sorted(p.name for p in (store / "runs").rglob("*.json")) == runs
    assert main(["sweep", str(good), "--out", str(store), "--workers", "0"]) == 0
    assert "1 already done" in capfd.readouterr().err


def test_no_swept_parameter_reports(tmp, capfd):
    assert main(["report", str(tmp / "store"), "--no-figures", "--out", str(tmp / "rep")]) == 0
    assert (tmp / "rep" / "explore_status.csv").read_text().splitlines()[0] == "ok"


# -- time and memory: a subprocess under a 2 GB address-space limit ------------------------------

LIMIT = 2 * 1024**3

HEAVY = [
    ("explore --map random --size 20000x20000", "--size"),
    ("explore --body physics --map rugged --cell-size 80", "--cell-size"),
    ("anomaly --width 2000 --height 2000 --steps 100000000", "--steps"),
    ("drive --timeout 1e12 --waypoints 99,99", "--timeout"),
    ("drive --cell-size 1e9", "--cell-size"),
    ("sweep {tmp}/manyseeds.toml --out {tmp}/h1", "seeds"),
    ("sweep {tmp}/manycount.toml --out {tmp}/h2", "seeds.count"),
    ("sweep {tmp}/bigmapfile.toml --out {tmp}/h3", "fixed.map"),
    ("render {tmp}/trace.npz --out {tmp}/h.mp4 --size 100000x100000", "--size"),
    ("render {tmp}/trace.npz --out {tmp}/h.mp4 --speed 1e-300", "--speed"),
    ("reproduce --seeds 100000000 --out {tmp}/h4", "--seeds"),
    ("explore --map {tmp}/bomb.npz", "--map"),
    ("sweep {tmp}/bombmap.toml --out {tmp}/h5", "fixed.map"),
    ("render {tmp}/tr_hugepos.npz --out {tmp}/h.mp4", "trace"),
    ("render {tmp}/fifo.npz --out {tmp}/h.mp4", "trace"),
    ("explore --map {tmp}/fifo.npy", "--map"),
    ("sweep {tmp}/fifo --out {tmp}/h6", "fifo"),
    ("drive --physics-dt 1e-9", "--physics-dt"),
]

#: Peak memory a refusal of an oversized input may take, interpreter and imports included.
PEAK_MB = 300
BOMBS = [
    ("explore --map {tmp}/bomb.npz", "--map"),  # ~1 MB file, ~920 MB inflated
    ("sweep {tmp}/bombmap.toml --out {tmp}/b1", "fixed.map"),
    ("render {tmp}/tr_hugepos.npz --out {tmp}/b.mp4", "trace"),  # header: 10**9 samples
    ("render {tmp}/tr_robots.npz --out {tmp}/b.mp4", "trace"),  # header: 10**9 robots
]
# VmHWM (this address space's peak RSS, KB), not ru_maxrss: Linux carries ru_maxrss over
# execve, so a child of the big pytest process would report pytest's own peak.
PEAK = """
import sys
from marsbullet.cli.main import main
status = main(sys.argv[2:])
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")]
with open(sys.argv[1], "w") as fh:
    fh.write(hwm[0].split()[1])
sys.exit(status)
"""


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("row, option", BOMBS, ids=[r for r, _ in BOMBS])
def test_oversized_inputs_are_refused_in_bounded_peak_memory(row, option, tmp, tmp_path):
    # The peak RSS of the refusing process itself, measured inside a fresh interpreter:
    # inflating the bomb first would take ~1 GB.
    argv = [a.format(tmp=tmp) for a in row.split()]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    peak_file = tmp_path / "peak"
    proc = subprocess.run(
        [sys.executable, "-c", PEAK, str(peak_file), *argv],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and option in proc.stderr
    peak_mb = int(peak_file.read_text()) / 1024
    assert peak_mb <= PEAK_MB, f"{row}: {peak_mb:.0f} MB"


def _limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


@pytest.mark.parametrize("row, option", HEAVY, ids=[r for r, _ in HEAVY])
def test_heavy_bad_input_fails_fast_in_bounded_memory(row, option, tmp):
    argv = [a.format(tmp=tmp) for a in row.split()]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(
        [sys.executable, "-m", "marsbullet.cli.main", *argv],
        capture_output=True,
        text=True,
        env=env,
        preexec_fn=_limit,
        timeout=60,
    )
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and option in proc.stderr
    # CPU seconds, not wall time: a loaded machine stretches the wall clock, not the work.
    # Interpreter start and imports included; building the input first would take minutes.
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    assert cpu < 8.0


# -- the Python API, streams, and inputs accepted on purpose -----------------------------


def test_the_python_api_refuses_bools_and_takes_numpy_seeds_as_int():
    from pydantic import ValidationError

    from marsbullet.core.errors import InputError
    from marsbullet.missions import exploration
    from marsbullet.runs import dumps

    with pytest.raises(ValidationError, match="robots"):
        exploration.Params(robots=True)
    params = exploration.Params(map="random", size=(12, 12))
    with pytest.raises(InputError, match="seed"):
        exploration.run(params, True)
    with pytest.raises(InputError, match="seed"):
        exploration.run(params, 2**63)
    record = exploration.run(params, np.int64(3))
    assert type(record["seed"]) is int and record == exploration.run(params, 3)
    assert '"seed":3' in dumps(record)


@pytest.mark.parametrize("redirect", ["closed", "full"])
def test_a_closed_or_full_stdout_is_one_line_before_the_run(redirect, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-m", "marsbullet.cli.main", "explore", "--map", "random",
            "--size", "12x12", "--json"]  # fmt: skip
    if redirect == "closed":
        proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                              text=True, preexec_fn=lambda: os.close(1))  # fmt: skip
    else:
        with open("/dev/full", "w") as full:
            proc = subprocess.run(argv, stdout=full, stderr=subprocess.PIPE, env=env, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "stdout" in lines[0], proc.stderr


def test_a_sweep_with_stderr_closed_still_completes(tmp, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-m", "marsbullet.cli.main", "sweep", str(tmp / "ok.toml"),
            "--out", str(tmp_path / "s"), "--workers", "0"]  # fmt: skip
    proc = subprocess.run(argv, stdout=subprocess.PIPE, env=env, preexec_fn=lambda: os.close(2))
    assert proc.returncode == 0
    assert (tmp_path / "s" / "summary.csv").read_text().count("\n") == 2


def test_a_broken_manifest_line_is_skipped_with_a_warning(tmp, tmp_path, capfd):
    import shutil

    store = tmp_path / "store"
    shutil.copytree(tmp / "store", store)
    with open(store / "manifest.jsonl", "a") as fh:
        fh.write("[1, 2]\n{not json\n")
    capfd.readouterr()
    assert main(["report", str(store), "--no-figures"]) == 0
    err = capfd.readouterr().err
    assert "line 3 skipped" in err and "line 4 skipped" in err and "Traceback" not in err


def test_a_bom_in_a_sweep_file_is_read_as_utf8(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + SWEEPS["ok"].encode())
    assert len(load_sweep(path).tasks) == 1


@pytest.mark.parametrize("argv", [["sweep", "{ok}", "--out", ""], ["reproduce", "--out", ""],
                                  ["report", "{store}", "--out", ""]])  # fmt: skip
def test_an_empty_out_is_refused(argv, tmp, capfd):
    argv = [a.format(ok=tmp / "ok.toml", store=tmp / "store") for a in argv]
    capfd.readouterr()
    assert _exit(argv) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and "--out" in err


def test_reproduce_claims_new_folders_and_resumes_only_in_its_own(tmp_path):
    # (a full reproduce resuming in its folder: tests/report/test_reproduce.py)
    from marsbullet.cli.reproduce import claim_out
    from marsbullet.core.errors import InputError

    out = tmp_path / "r"
    claim_out(out, "anomaly")  # new: claimed
    assert json.loads((out / ".marsbullet-study").read_text()) == {"study": "anomaly"}
    (out / "runs.csv").write_text("its own output\n")
    assert claim_out(out, "anomaly") == out  # its own folder: resumed
    with pytest.raises(InputError, match="holds the 'anomaly' study"):
        claim_out(out, "exploration")
    legacy = tmp_path / "legacy"  # results written before markers: known by their store
    (legacy / "store").mkdir(parents=True)
    entry = {"event": "start", "sweep": {"path": "marsbullet reproduce exploration"}}
    (legacy / "store" / "manifest.jsonl").write_text(json.dumps(entry) + "\n")
    assert claim_out(legacy, "exploration") == legacy
    with pytest.raises(InputError, match="holds no results"):
        claim_out(_user_folder(tmp_path), "anomaly")


def _user_folder(tmp_path: Path) -> Path:
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "summary.json").write_text("{}\n")
    return folder
