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


def quiet_native_output() -> None:
    """For a worker process: drop what native code prints on fd 1 from now on (the worker's
    results travel through the pool, never through its stdout)."""
    os.environ[QUIET_NATIVE_ENV] = "1"
    with contextlib.suppress(Exception):
        sys.stdout.flush()
        sys.stderr.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    # PyBullet prints its build banner on stderr when first imported: import it now, with fd 2
    # pointing nowhere for that moment only (tracebacks and warnings keep their stderr)
    saved = os.dup(2)
    try:
        os.dup2(devnull, 2)
        with contextlib.suppress(ImportError):  # a grid-only install still runs its sweeps
            import pybullet  # noqa: F401
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


@contextlib.contextmanager
def c_stdout_to_stderr() -> Iterator[None]:
    """PyBullet's C code prints to fd 1 (e.g. "argv[0]="), which would corrupt --json output:
    send it to stderr (or nowhere, in a quiet worker)."""
    fd = 1  # the C-level stdout, whatever Python's sys.stdout has been replaced with
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    saved = os.dup(fd)
    quiet = os.environ.get(QUIET_NATIVE_ENV) == "1"
    target = os.open(os.devnull, os.O_WRONLY) if quiet else 2
    try:
        os.dup2(target, fd)
        yield
    finally:
        _LIBC.fflush(None)  # C stdio buffers what PyBullet printed: flush it to stderr
        os.dup2(saved, fd)
        os.close(saved)
        if quiet:
            os.close(target)
