"""C-level stdout redirection: native libraries (PyBullet) print to fd 1, which would corrupt
``--json`` output on stdout."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator

_LIBC = ctypes.CDLL(None)
#: Set in sweep workers: native chatter (PyBullet's banner, "argv[0]=") goes nowhere, so it
#: does not break the sweep's progress bar once per run. Errors still reach Python as exceptions.
QUIET_NATIVE_ENV = "MARSBULLET_QUIET_NATIVE"


@contextlib.contextmanager
def _fd_pointed_at(fd: int, target: int) -> Iterator[None]:
    """File descriptor ``fd`` writes to ``target`` inside the block (C stdio flushed first and
    last, so nothing printed inside lands outside it)."""
    with contextlib.suppress(Exception):
        sys.stdout.flush()
        sys.stderr.flush()
    saved = os.dup(fd)
    try:
        os.dup2(target, fd)
        yield
    finally:
        _LIBC.fflush(None)  # C stdio buffers what PyBullet printed: flush it where it was meant
        os.dup2(saved, fd)
        os.close(saved)


def quiet_native_output() -> None:
    """For a worker process: drop what native code prints on fd 1 from now on (the worker's
    results travel through the pool, never through its stdout); see :func:`pybullet_import`."""
    os.environ[QUIET_NATIVE_ENV] = "1"
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)


@contextlib.contextmanager
def pybullet_import() -> Iterator[None]:
    """Around ``import pybullet``: its build banner (stderr) goes nowhere in a quiet worker, so
    only processes that build a world pay for the import and none prints the banner into a
    sweep's progress bar. Elsewhere it stays on stderr, and fd 1 is kept clean for --json."""
    if os.environ.get(QUIET_NATIVE_ENV) != "1":
        with c_stdout_to_stderr():
            yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        with _fd_pointed_at(2, devnull):
            yield
    finally:
        os.close(devnull)


@contextlib.contextmanager
def c_stdout_to_stderr() -> Iterator[None]:
    """PyBullet's C code prints to fd 1 (e.g. "argv[0]="), which would corrupt --json output:
    send it to stderr. In a quiet worker fd 1 already goes nowhere: leave it there."""
    if os.environ.get(QUIET_NATIVE_ENV) == "1":
        yield
        return
    with _fd_pointed_at(1, 2):  # fd 1: the C-level stdout, whatever sys.stdout has become
        yield


def _is_dev_full(st: os.stat_result) -> bool:
    import stat

    return stat.S_ISCHR(st.st_mode) and st.st_rdev == os.makedev(1, 7)


def check_stdout(fd: int = 1, name: str = "stdout") -> None:
    """Before a run: its result can be printed on ``fd`` (open for writing, not ``/dev/full``);
    InputError naming ``name`` otherwise, so a run is never computed only to be lost."""
    import fcntl

    from marsbullet.core.errors import InputError

    try:
        st = os.fstat(fd)
        flags = fcntl.fcntl(fd, fcntl.F_GETFL)
    except OSError:
        raise InputError(name, "is closed: the result could not be printed") from None
    if flags & os.O_ACCMODE == os.O_RDONLY:
        raise InputError(name, "is not open for writing: the result could not be printed")
    if _is_dev_full(st):
        raise InputError(name, "is /dev/full: the result could not be printed")
