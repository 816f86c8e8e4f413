"""Output paths checked before any work: a folder that cannot be made or a file that cannot be
written is an :class:`InputError` naming the option (``--out``, ``--trace``), not a traceback
after the run."""

from __future__ import annotations

import os
from pathlib import Path

from marsbullet.core.errors import InputError


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _blocking_file(path: Path) -> Path | None:
    """The first ancestor of ``path`` (itself included) that exists and is not a folder."""
    for p in (path, *path.parents):
        if p.exists():
            return None if p.is_dir() else p
    return None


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


def writable_dir(path: str | os.PathLike[str], flag: str) -> Path:
    """Make sure folder ``path`` exists (creating it) and can be written; InputError naming
    ``flag`` otherwise."""
    p = Path(path)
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
    return p


def writable_file(path: str | os.PathLike[str], flag: str) -> Path:
    """Make sure file ``path`` can be written (its folder is created); InputError naming
    ``flag`` otherwise. The file itself is not created."""
    p = Path(path)
    if str(path).strip() == "":
        raise InputError(flag, "expected a file name")
    if p.is_dir():
        raise InputError(flag, f"{p} is a folder, not a file")
    writable_dir(p.parent if str(p.parent) else Path("."), flag)
    return p
