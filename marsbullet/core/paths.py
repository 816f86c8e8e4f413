"""Paths checked before any work, and files written so that nothing half-done is ever seen.

* :func:`writable_dir`, :func:`writable_file`: an output that cannot be written (a folder that
  cannot be made, a special file such as ``/dev/full`` or a FIFO, a full disk) is an
  :class:`InputError` naming the option (``--out``, ``--trace``) before the run, not a traceback
  after it.
* :func:`temporary_name`, :func:`atomic_output`, :func:`atomic_write`: every output file is
  written under a temporary name in its own folder (``.<name>.tmp-<pid>``) and renamed
  over the final name only when complete. The temporary file is removed on every exit path but a
  kill; :func:`clean_stale` removes what a killed process (a pid no longer alive) left behind.
* Nothing is ever written inside the installed package (its maps, URDFs and cost table are
  read-only data): an output there is refused before the run, and by the writers themselves.
* :func:`regular_input`: an input path that must be a regular file (a FIFO would block for ever,
  a device never ends), refused with a message that says what it is.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
from collections.abc import Iterator
from pathlib import Path

from marsbullet.core.errors import InputError

#: Free space an output's folder must have before a run starts [bytes]: the size class of a trace
#: or a video (both well under this for the runs the limits allow; see docs/video.md).
MIN_FREE = 16 * 1024**2

_TMP = re.compile(r"^\..+\.tmp-(\d+)$")


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _blocking_file(path: Path) -> Path | None:
    """The first ancestor of ``path`` (itself included) that exists and is not a folder."""
    for p in (path, *path.parents):
        if p.exists():
            return None if p.is_dir() else p
    return None


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISDIR(mode):
        return "a folder"
    return "not a regular file"


def _probe(folder: Path, flag: str) -> None:
    """Create and delete a small file in ``folder``: the one reliable test of writability."""
    probe = folder / f".marsbullet-probe-{os.getpid()}"
    try:
        with open(probe, "wb") as fh:
            fh.write(b"")
    except OSError as exc:
        raise InputError(flag, f"cannot write in {folder}: {_reason(exc)}") from None
    try:
        probe.unlink()
    except OSError:
        pass


def _check_free(folder: Path, flag: str, need: int) -> None:
    try:
        st = os.statvfs(folder)
    except OSError:
        return  # no statvfs here: the write itself will tell
    free = st.f_bavail * st.f_frsize
    if free < need:
        raise InputError(
            flag,
            f"{folder} has {free / 1024**2:.1f} MB free; at least {need / 1024**2:.0f} MB needed",
        )


def _package_root() -> Path:
    return Path(__file__).resolve().parents[1]


def outside_package(path: str | os.PathLike[str], flag: str) -> Path:
    """``path`` unless it lies inside the installed ``marsbullet`` package (InputError naming
    ``flag``): the package's files are read-only data for every command."""
    p = Path(path)
    package = _package_root()
    resolved = p.resolve()
    if resolved == package or package in resolved.parents:
        raise InputError(
            flag, f"{p} is inside the installed marsbullet package ({package}): write elsewhere"
        )
    return p


def writable_dir(path: str | os.PathLike[str], flag: str, min_free: int = 0) -> Path:
    """Make sure folder ``path`` exists (creating it), can be written and has ``min_free`` bytes
    free; InputError naming ``flag`` otherwise."""
    if str(path).strip() == "":
        raise InputError(flag, "expected a folder name, got an empty string")
    p = outside_package(path, flag)
    if p.exists() and not p.is_dir():
        raise InputError(flag, f"{p} exists and is not a folder")
    blocker = _blocking_file(p.parent)
    if blocker is not None:
        raise InputError(flag, f"cannot create {p}: {blocker} is a file, not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(flag, f"cannot create {p}: {_reason(exc)}") from None
    _probe(p, flag)
    if min_free:
        _check_free(p, flag, min_free)
    return p


def writable_file(path: str | os.PathLike[str], flag: str, min_free: int = MIN_FREE) -> Path:
    """Make sure file ``path`` can be written: not a folder or a special file (``/dev/full``, a
    FIFO), its folder created, writable and with ``min_free`` bytes free; InputError naming
    ``flag`` otherwise. The file itself is not created, and stale temporary files of killed
    writers in its folder are removed."""
    if str(path).strip() == "":
        raise InputError(flag, "expected a file name, got an empty string")
    p = outside_package(path, flag)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise InputError(flag, f"cannot use {p}: {_reason(exc)}") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise InputError(flag, f"{p} is a folder, not a file")
    if mode is not None and not stat.S_ISREG(mode):
        raise InputError(flag, f"{p} is {_kind(mode)}: give a regular file name")
    folder = p.parent if str(p.parent) else Path(".")
    writable_dir(folder, flag, min_free)
    clean_stale(folder)
    return p


def _same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    try:
        return os.path.samefile(a, b)  # hard links and symlinks too
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


def distinct_files(
    outputs: list[tuple[str, str | os.PathLike[str] | None]],
    inputs: list[tuple[str, str | os.PathLike[str] | None]] = (),  # type: ignore[assignment]
) -> None:
    """No output names the same file as another output or as an input (InputError naming the
    output's flag), checked before the run: one would silently replace the other."""
    seen = [(flag, path) for flag, path in inputs if path]
    for flag, path in outputs:
        if not path:
            continue
        for other, earlier in seen:
            if _same_file(path, earlier):
                raise InputError(flag, f"{path} is also {other}: give each its own file")
        seen.append((flag, path))


def regular_input(path: str | os.PathLike[str], flag: str, what: str = "file") -> Path:
    """``path`` exists and is a regular file (InputError naming ``flag``, saying what it is
    instead: missing, a folder, a FIFO, a device)."""
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        raise InputError(flag, f"{what} not found: {path}") from None
    except OSError as exc:
        raise InputError(flag, f"cannot read {path}: {_reason(exc)}") from None
    if not stat.S_ISREG(mode):
        raise InputError(flag, f"{path} is {_kind(mode)}, not a {what}")
    return p


# -- temporary names ---------------------------------------------------------------------------


def temporary_name(path: str | os.PathLike[str]) -> Path:
    """Where ``path`` is written before it is complete: ``.<name>.tmp-<pid>`` in the same folder
    (same file system, so the rename is atomic). No extension of its own, so no reader looking
    for ``*.json`` or ``*.npz`` ever takes it for a finished file."""
    p = Path(path)
    return p.with_name(f".{p.name}.tmp-{os.getpid()}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    return True


def clean_stale(folder: str | os.PathLike[str], everyone: bool = False) -> int:
    """Remove temporary files (:func:`temporary_name`) in ``folder`` left by writers that were
    killed: those whose pid is not alive (``everyone``: all of them, for a folder this process
    holds locked). Returns how many were removed."""
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for entry in entries:
        m = _TMP.match(entry.name)
        if not m or not entry.is_file(follow_symlinks=False):
            continue
        pid = int(m.group(1))
        if everyone or (pid != os.getpid() and not _alive(pid)):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
                removed += 1
    return removed


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_output(
    path: str | os.PathLike[str], sync: bool = False, sync_dir: bool | None = None
) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s content to; on success it is renamed over
    ``path`` (``sync``: the file fsynced first; ``sync_dir``, default ``sync``: the folder after,
    making the rename durable), on any error or exception it is removed, so ``path`` holds either
    its old content or the whole new one."""
    final = outside_package(path, "output")
    tmp = temporary_name(final)
    try:
        yield tmp
        if sync:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    if sync if sync_dir is None else sync_dir:
        _fsync_dir(final.parent)


def atomic_write(
    path: str | os.PathLike[str], data: bytes, sync: bool = True, sync_dir: bool = True
) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one
    (``sync``: the file fsynced; ``sync_dir``: the rename made durable too)."""
    final = outside_package(path, "output")
    final.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(final, sync=sync, sync_dir=sync and sync_dir) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


# -- content ----------------------------------------------------------------------------------

_DIGESTS: dict[tuple[str, int, int, int], str] = {}


def file_sha256(path: str | os.PathLike[str], flag: str, what: str = "file") -> str:
    """SHA-256 of the regular file at ``path``, read in chunks (bounded memory); the same file
    unchanged (inode, size, mtime) is hashed once per process. InputError naming ``flag`` if it
    is missing or not a regular file."""
    import hashlib

    p = regular_input(path, flag, what)
    st = p.stat()
    ident = (str(p.resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    if ident not in _DIGESTS:
        digest = hashlib.sha256()
        try:
            with open(p, "rb") as fh:
                while chunk := fh.read(1 << 20):
                    digest.update(chunk)
        except OSError as exc:
            raise InputError(flag, f"cannot read {path}: {_reason(exc)}") from None
        _DIGESTS[ident] = digest.hexdigest()
    return _DIGESTS[ident]
