"""core/paths, core/docblocks and core/seeding to the letter: each refusal's exact field and
message, the free-space boundary, what the liveness probe does to the process it probes, which
fsyncs a durable write makes, and the docs-block edits on pages that repeat a block (fast enough
for the mutation run, docs/testing.md)."""

from __future__ import annotations

import errno
import locale
import os
import stat
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from marsbullet.core import paths
from marsbullet.core.docblocks import block, check_rewritable, markers, read_page, write_block
from marsbullet.core.errors import InputError
from marsbullet.core.seeding import MAX_SEED, check_seed


def _refused(fn, *args, field: str, message: str, **kwargs) -> None:
    with pytest.raises(InputError) as err:
        fn(*args, **kwargs)
    assert (err.value.field, err.value.message) == (field, message)


def _free(monkeypatch, free: int) -> None:
    """Every folder reports ``free`` bytes available."""
    monkeypatch.setattr(
        os, "statvfs", lambda _: SimpleNamespace(f_bavail=free // 4096, f_frsize=4096)
    )


# -- core/paths --------------------------------------------------------------------------------


def test_reason_is_the_system_message_or_the_whole_error():
    assert paths._reason(OSError(errno.ENOENT, "No such file")) == "No such file"
    assert paths._reason(OSError("plain words")) == "plain words"


def test_a_folder_that_refuses_the_probe_is_named_with_the_flag():
    # /proc takes no new files, even from root
    _refused(paths._probe, Path("/proc"), "--out", field="--out",
             message="cannot write in /proc: No such file or directory")  # fmt: skip
    _refused(paths.writable_dir, "/proc", "--o5", field="--o5",
             message="cannot write in /proc: No such file or directory")  # fmt: skip


def test_free_space_exactly_enough_passes_and_less_is_refused_in_mb(tmp_path, monkeypatch):
    _free(monkeypatch, 16 * 1024**2)
    paths._check_free(tmp_path, "--out", 16 * 1024**2)  # exactly what is needed
    _refused(paths._check_free, tmp_path, "--out", 16 * 1024**2 + 1, field="--out",
             message=f"{tmp_path} has 16.0 MB free; at least 16 MB needed")  # fmt: skip
    _free(monkeypatch, 100 * 1024**2)  # MB are MiB: 100 and 1000 of them, not 99.8 and 998
    _refused(paths._check_free, tmp_path, "--out", 1000 * 1024**2, field="--out",
             message=f"{tmp_path} has 100.0 MB free; at least 1000 MB needed")  # fmt: skip
    _free(monkeypatch, 3 * 1024**2 // 2)
    _refused(paths.writable_file, tmp_path / "t.npz", "--trace", field="--trace",
             message=f"{tmp_path} has 1.5 MB free; at least 16 MB needed")  # fmt: skip


def test_a_folder_asks_no_free_space_unless_told(tmp_path, monkeypatch):
    _free(monkeypatch, 0)
    assert paths.writable_dir(tmp_path / "out", "--out") == tmp_path / "out"


def test_empty_and_package_paths_are_refused_with_the_flag(tmp_path):
    _refused(paths.writable_dir, "", "--out", field="--out",
             message="expected a folder name, got an empty string")  # fmt: skip
    _refused(paths.writable_file, " ", "--trace", field="--trace",
             message="expected a file name, got an empty string")  # fmt: skip
    pkg = paths._package_root()
    _refused(paths.writable_dir, pkg / "maps", "--out", field="--out",
             message=f"{pkg / 'maps'} is inside the installed marsbullet package ({pkg}): "
                     "write elsewhere")  # fmt: skip
    _refused(paths.writable_file, pkg / "t.npz", "--trace", field="--trace",
             message=f"{pkg / 't.npz'} is inside the installed marsbullet package ({pkg}): "
                     "write elsewhere")  # fmt: skip


def test_distinct_files_sees_hard_links_and_skips_unset_outputs(tmp_path):
    first = tmp_path / "a.npz"
    first.write_bytes(b"trace")
    os.link(first, tmp_path / "b.npz")  # another name, the same file
    _refused(paths.distinct_files, [("--trace", first), ("--video", tmp_path / "b.npz")],
             field="--video", message=f"{tmp_path / 'b.npz'} is also --trace: give each its "
                                      "own file")  # fmt: skip
    _refused(paths.distinct_files, [("--trace", None), ("--video", first), ("--csv", first)],
             field="--csv", message=f"{first} is also --video: give each its own file")  # fmt: skip
    paths.distinct_files([("--trace", first), ("--video", tmp_path / "c.mp4")])


def test_regular_input_says_what_it_wanted_and_why_it_could_not_look(tmp_path):
    (tmp_path / "dir").mkdir()
    (tmp_path / "file.txt").write_text("x")
    _refused(paths.regular_input, tmp_path / "dir", "--map", field="--map",
             message=f"{tmp_path / 'dir'} is a folder, not a file")  # fmt: skip
    inside = tmp_path / "file.txt" / "x"
    _refused(paths.regular_input, inside, "--map", field="--map",
             message=f"cannot read {inside}: Not a directory")  # fmt: skip
    _refused(paths.file_sha256, tmp_path / "dir", "--map", field="--map",
             message=f"{tmp_path / 'dir'} is a folder, not a file")  # fmt: skip
    _refused(paths.file_sha256, tmp_path / "dir", "--map", "map", field="--map",
             message=f"{tmp_path / 'dir'} is a folder, not a map")  # fmt: skip


def test_a_regular_file_that_cannot_be_read_is_named():
    # /proc/self/mem is a regular file whose first page is never mapped: reading it fails
    _refused(paths.file_sha256, "/proc/self/mem", "--map", field="--map",
             message="cannot read /proc/self/mem: Input/output error")  # fmt: skip


def test_the_liveness_probe_leaves_the_probed_process_running(monkeypatch):
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        assert paths._alive(child.pid)
        with pytest.raises(subprocess.TimeoutExpired):  # still running: no signal was sent
            child.wait(timeout=0.5)
    finally:
        child.kill()
        child.wait()
    assert not paths._alive(child.pid)

    def not_yours(pid: int, sig: int) -> None:
        raise PermissionError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "kill", not_yours)
    assert paths._alive(child.pid)  # another user's live process


def test_clean_stale_counts_only_what_it_removed(tmp_path, monkeypatch):
    assert paths.clean_stale(tmp_path / "no such folder") == 0
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / "target").write_bytes(b"a finished file")
    link = tmp_path / f".t.npz.tmp-{dead.pid}"
    link.symlink_to(tmp_path / "target")  # a link is never a temporary file of a writer
    assert paths.clean_stale(tmp_path) == 0 and link.is_symlink()
    link.unlink()
    stale = tmp_path / f".t.npz.tmp-{dead.pid}"
    stale.write_bytes(b"half")

    def taken(path: object) -> None:  # another cleaner got there first
        raise FileNotFoundError(errno.ENOENT, "No such file or directory")

    monkeypatch.setattr(os, "unlink", taken)
    assert paths.clean_stale(tmp_path) == 0


def test_atomic_write_syncs_the_file_and_then_its_folder(tmp_path, monkeypatch):
    synced: list[str] = []
    real = os.fsync

    def record(fd: int) -> None:
        synced.append("folder" if stat.S_ISDIR(os.fstat(fd).st_mode) else "file")
        real(fd)

    monkeypatch.setattr(os, "fsync", record)
    cases = [({}, ["file", "folder"]), ({"sync": False}, []), ({"sync_dir": False}, ["file"])]
    for kwargs, expected in cases:
        synced.clear()
        paths.atomic_write(tmp_path / "f.bin", b"data", **kwargs)
        assert synced == expected, kwargs
        assert (tmp_path / "f.bin").read_bytes() == b"data"


# -- core/docblocks ----------------------------------------------------------------------------


def test_check_rewritable_names_its_field_and_needs_write_bits_and_a_writable_folder(
    tmp_path, monkeypatch
):
    page = tmp_path / "p.md"
    page.write_text("text\n")
    for mode in (0o444, 0o555):  # no write bit for anyone (execute bits do not count)
        page.chmod(mode)
        _refused(check_rewritable, page, field="--docs",
                 message=f"{page} cannot be rewritten: it is read-only")  # fmt: skip
    page.chmod(0o644)
    gone = tmp_path / "gone.md"
    _refused(check_rewritable, gone, "--page", field="--page",
             message=f"cannot use {gone}: No such file or directory")  # fmt: skip
    real = os.access

    def folder_locked(path, mode, **kwargs) -> bool:  # the page's folder takes no new names
        if Path(path) == tmp_path and mode & os.W_OK:
            return False
        return real(path, mode, **kwargs)

    monkeypatch.setattr(os, "access", folder_locked)
    _refused(check_rewritable, page, field="--docs",
             message=f"{page} cannot be rewritten: it is read-only")  # fmt: skip


def test_read_page_and_write_block_pass_their_field_on(tmp_path):
    begin, end = markers("who")
    page = tmp_path / "p.md"
    page.write_text(f"{begin}\nbody\n{end}\n")
    page.chmod(0o444)
    _refused(read_page, page, "who", "--page", field="--page",
             message=f"{page} cannot be rewritten: it is read-only")  # fmt: skip
    _refused(write_block, page, "who", "new", "--page", field="--page",
             message=f"{page} cannot be rewritten: it is read-only")  # fmt: skip
    page.chmod(0o644)
    _refused(write_block, page, "other", "new", field="--docs",
             message=f"{page} has no generated block ({markers('other')[0]})")  # fmt: skip


def test_pages_are_read_as_utf8_whatever_the_locale(tmp_path):
    begin, end = markers("who")
    page = tmp_path / "p.md"
    page.write_text(f"≥ 80 %\n{begin}\ncafé\n{end}\n", encoding="utf-8")
    old = locale.setlocale(locale.LC_CTYPE)
    try:
        locale.setlocale(locale.LC_CTYPE, "C")
        if locale.getpreferredencoding(False).lower().replace("-", "") == "utf8":
            pytest.skip("the C locale is UTF-8 here (UTF-8 mode)")
        assert block(read_page(page, "who"), "who") == "café"
    finally:
        locale.setlocale(locale.LC_CTYPE, old)


def test_block_keeps_the_bodys_own_spaces_and_reads_the_first_block():
    begin, end = markers("who")
    assert block(f"a\n{begin}\n  two words  \n{end}\nb", "who") == "  two words  "
    assert block(f"{begin}XX marks\n{end}", "who") == "XX marks"
    twice = f"{begin}\nfirst\n{end}\nmiddle\n{begin}\nsecond\n{end}\ntail"
    assert block(twice, "who") == "first"
    # a begin marker repeated before the end: the block is everything up to the first end,
    # exactly what write_block replaces
    assert block(f"{begin}\nA\n{begin}\nB\n{end}", "who") == f"A\n{begin}\nB"


def test_write_block_replaces_the_first_block_only_and_keeps_the_bodys_spaces(tmp_path):
    begin, end = markers("who")
    page = tmp_path / "p.md"
    page.write_text(f"head\n{begin}\nold\n{end}\nmiddle\n{begin}\nsecond\n{end}\ntail\n")
    page.chmod(0o640)
    write_block(page, "who", "\n  indented\n")
    assert page.read_text() == (
        f"head\n{begin}\n  indented\n{end}\nmiddle\n{begin}\nsecond\n{end}\ntail\n"
    )
    assert stat.S_IMODE(page.stat().st_mode) == 0o640  # the page keeps its permissions


# -- core/seeding ------------------------------------------------------------------------------


def test_check_seed_names_seed_and_says_what_it_got():
    _refused(check_seed, True, field="seed",
             message="must be a non-negative integer, got True")  # fmt: skip
    _refused(check_seed, -1, field="seed", message="must be in 0..2**63-1, got -1")
    _refused(check_seed, MAX_SEED + 1, "--seed", field="--seed",
             message=f"must be in 0..2**63-1, got {MAX_SEED + 1}")  # fmt: skip


def test_file_sha256_reads_in_bounded_chunks(tmp_path):
    import hashlib
    import tracemalloc

    data = os.urandom(8 << 20)
    (tmp_path / "big.bin").write_bytes(data)
    tracemalloc.start()
    try:
        digest = paths.file_sha256(tmp_path / "big.bin", "--map")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert digest == hashlib.sha256(data).hexdigest()
    assert peak < 4 << 20, peak  # 1 MiB chunks (two alive at most), never the whole 8 MiB
