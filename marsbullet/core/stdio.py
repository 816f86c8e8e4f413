"""C-level stdout redirection: native libraries (PyBullet) print to fd 1, which would corrupt
``--json`` output on stdout."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def c_stdout_to_stderr() -> Iterator[None]:
    """PyBullet's C code prints to fd 1 (e.g. "argv[0]="), which would corrupt --json output."""
    fd = 1  # the C-level stdout, whatever Python's sys.stdout has been replaced with
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    saved = os.dup(fd)
    try:
        os.dup2(2, fd)
        yield
    finally:
        _LIBC.fflush(None)  # C stdio buffers what PyBullet printed: flush it to stderr
        os.dup2(saved, fd)
        os.close(saved)
