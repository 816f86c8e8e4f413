"""Every refusal of core/paths and core/docblocks names the flag it was given and says why:
the bad-input table checks the commands end to end, these check each refusal directly (fast
enough for the mutation run, docs/testing.md)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from marsbullet.core import paths
from marsbullet.core.docblocks import block, check_rewritable, markers, read_page, write_block
from marsbullet.core.errors import InputError


def _refused(fn, *args, flag: str, says: str, **kwargs) -> InputError:
    with pytest.raises(InputError) as err:
        fn(*args, **kwargs)
    assert err.value.field == flag and says in err.value.message, err.value
    assert str(err.value).startswith(f"{flag}: ")
    return err.value


@pytest.fixture
def where(tmp_path) -> Path:
    (tmp_path / "file.txt").write_text("in the way\n")
    (tmp_path / "dir").mkdir()
    os.mkfifo(tmp_path / "fifo")
    return tmp_path


def test_writable_dir_refusals_name_the_flag(where):
    _refused(paths.writable_dir, "  ", "--out", flag="--out", says="empty string")
    _refused(paths.writable_dir, where / "file.txt", "--out", flag="--out", says="not a folder")
    _refused(paths.writable_dir, where / "file.txt" / "x", "--o2", flag="--o2",
             says="file.txt is a file, not a folder")  # fmt: skip
    _refused(paths.writable_dir, "/proc/no/such", "--o3", flag="--o3", says="cannot create")
    _refused(paths.writable_dir, where, "--o4", 1 << 62, flag="--o4", says="MB free")
    assert paths.writable_dir(where / "new" / "deep", "--out") == where / "new" / "deep"
    assert (where / "new" / "deep").is_dir()
    assert not list(where.glob("**/.marsbullet-probe-*"))  # the probe is removed


def test_writable_file_refusals_name_the_flag(where):
    _refused(paths.writable_file, "", "--trace", flag="--trace", says="empty string")
    _refused(paths.writable_file, where / "dir", "--trace", flag="--trace", says="is a folder")
    _refused(paths.writable_file, where / "fifo", "--video", flag="--video", says="a FIFO")
    _refused(paths.writable_file, "/dev/null", "--video", flag="--video", says="a device")
    _refused(paths.writable_file, where / "file.txt" / "t.npz", "--t2", flag="--t2",
             says="Not a directory")  # fmt: skip
    _refused(paths.writable_file, where / "big.npz", "--t3", 1 << 62, flag="--t3", says="MB")
    out = paths.writable_file(where / "sub" / "t.npz", "--trace")
    assert out == where / "sub" / "t.npz" and (where / "sub").is_dir() and not out.exists()
    os.chdir(where)
    assert paths.writable_file("bare.npz", "--trace") == Path("bare.npz")  # its folder: "."


def test_writable_file_removes_dead_writers_files_in_its_folder(where):
    import subprocess
    import sys

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = where / f".t.npz.tmp-{dead.pid}"
    stale.write_bytes(b"half")
    paths.writable_file(where / "t.npz", "--trace")
    assert not stale.exists()


def test_inputs_and_package_refusals_name_the_flag(where):
    _refused(paths.regular_input, where / "gone.npy", "--map", flag="--map", says="not found")
    _refused(paths.regular_input, where / "dir", "--map", "map", flag="--map",
             says="is a folder, not a map")  # fmt: skip
    _refused(paths.regular_input, where / "fifo", "trace", flag="trace", says="a FIFO")
    assert paths.regular_input(where / "file.txt", "--map") == where / "file.txt"
    pkg = paths._package_root()
    assert (pkg / "core" / "paths.py").is_file()  # the package itself, not its parent
    _refused(paths.outside_package, pkg / "x.json", "--out", flag="--out", says="inside")
    _refused(paths.atomic_write, pkg / "x.json", b"{}", flag="output", says="inside")
    _refused(paths.file_sha256, where / "gone", "--map", flag="--map", says="not found")
    _refused(paths.distinct_files, [("--trace", where / "a"), ("--video", where / "a")],
             flag="--video", says="is also --trace")  # fmt: skip


def test_kinds_and_temporary_names():
    import stat

    assert paths._kind(stat.S_IFIFO) == "a FIFO" and paths._kind(stat.S_IFCHR) == "a device"
    assert paths._kind(stat.S_IFBLK) == "a device" and paths._kind(stat.S_IFSOCK) == "a socket"
    assert paths._kind(stat.S_IFDIR) == "a folder" and paths._kind(0) == "not a regular file"
    assert paths.temporary_name("/a/b.json") == Path(f"/a/.b.json.tmp-{os.getpid()}")


def test_atomic_write_makes_folders_and_file_sha256_reads_it_all(tmp_path):
    import hashlib

    data = os.urandom(3 << 20)  # larger than one read chunk
    paths.atomic_write(tmp_path / "a" / "b" / "f.bin", data)
    assert (tmp_path / "a" / "b" / "f.bin").read_bytes() == data
    digest = paths.file_sha256(tmp_path / "a" / "b" / "f.bin", "--map")
    assert digest == hashlib.sha256(data).hexdigest()
    paths.atomic_write(tmp_path / "a" / "b" / "f.bin", b"new", sync=False)
    assert (
        paths.file_sha256(tmp_path / "a" / "b" / "f.bin", "--map")
        == hashlib.sha256(b"new").hexdigest()
    )  # a changed file is hashed again


def test_docblock_refusals_name_the_field(tmp_path):
    begin, end = markers("who")
    page = tmp_path / "p.md"
    _refused(read_page, page, "who", "--docs", flag="--docs", says="cannot read")
    page.write_text(f"{begin}\nonly the begin\n")
    _refused(read_page, page, "who", "--docs", flag="--docs", says="has no generated block")
    page.write_text(f"only the end\n{end}\n")
    _refused(read_page, page, "who", "--page", flag="--page", says="has no generated block")
    page.write_text(f"a\n{begin}\nbody\n{end}\nb\n")
    assert read_page(page, "who") == page.read_text() and block(page.read_text(), "who") == "body"
    page.chmod(0o444)
    _refused(check_rewritable, page, "--docs", flag="--docs", says="read-only")
    page.chmod(0o644)
    _refused(check_rewritable, tmp_path / "gone.md", "--d", flag="--d", says="cannot use")
    assert check_rewritable(page) == page
    write_block(page, "who", "\n\nnew\n\n")
    assert page.read_text() == f"a\n{begin}\nnew\n{end}\nb\n"
    (tmp_path / "latin1.md").write_bytes(f"{begin}\n\xe9\n{end}\n".encode("latin-1"))
    _refused(read_page, tmp_path / "latin1.md", "who", flag="--docs", says="cannot read")


ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "experiments" / "validation" / "reference_quick" / "runs.csv"


@pytest.mark.parametrize(
    "change, says",
    [(lambda L: [*L[:10], L[10][:20]], "line 11, column"),
     (lambda L: [*L[:5], "garbage,line\n", *L[6:]], "line 6, column 'strategy': 2 fields"),
     (lambda L: [L[0], L[1].replace("exploration,", "nonsense,", 1), *L[2:]], "column 'sweep'"),
     (lambda L: [L[0], L[1].replace(",ok,completed,True,", ",ok,completed,Yes,"), *L[2:]],
      "column 'completed'"),
     (lambda L: [L[0], L[1].replace(",ok,completed,True,", ",ok,completed,True,inf"), *L[2:]],
      "column 'steps'"),
     (lambda L: ["sweep,body\n", *L[1:]], "no column 'status'"),
     (lambda L: [], "empty file"),
     (lambda L: [L[0]], "no runs")],
)  # fmt: skip
def test_report_only_names_file_line_and_column(change, says, tmp_path):
    from marsbullet.cli.report_only import check_report_only

    lines = RUNS.read_text().splitlines(keepends=True)
    (tmp_path / "runs.csv").write_text("".join(change(lines)))
    err = _refused(check_report_only, tmp_path, None, flag=str(tmp_path / "runs.csv"), says=says)
    assert "runs.csv" in str(err)


def test_report_only_reads_a_good_folder_and_checks_the_page(tmp_path):
    from marsbullet.cli.report_only import check_report_only
    from marsbullet.report.validation import docs_marker

    (tmp_path / "runs.csv").write_text(RUNS.read_text())
    check_report_only(tmp_path, None)  # a good folder: no error
    page = tmp_path / "page.md"
    page.write_text("no block here\n")
    _refused(check_report_only, tmp_path, str(page), flag="--docs", says="has no block")
    page.write_text(docs_marker(tmp_path.name, "analysis") + "\n")
    check_report_only(tmp_path, str(page))
    _refused(check_report_only, tmp_path / "gone", None, flag="--out", says="does not exist")
    (tmp_path / "empty").mkdir()
    _refused(check_report_only, tmp_path / "empty", None, flag="--out", says="holds no runs")
