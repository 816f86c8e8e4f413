"""``marsbullet`` entry point.

Subcommands live in their own modules (``marsbullet.cli.<name>``) exposing
``register(subparsers)``; handlers return an exit status. User errors (:class:`InputError`)
become one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import importlib
import os
import signal
import sys
import threading

from marsbullet import __version__
from marsbullet.core.errors import EXIT_INPUT, InputError

SUBCOMMANDS = (
    "explore",
    "anomaly",
    "reproduce",
    "sweep",
    "report",
    "drive",
    "render",
    "calibrate",
)
#: Run commands: their flags come from their ``Params``, so building them imports the command's
#: module; only the subcommand being run (or asked for ``--help``) is built in full.
RUN_SUBCOMMANDS = ("explore", "anomaly", "drive")


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad flags in one line with exit status 2 (no usage dump)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _selected(argv: list[str] | None) -> str | None:
    for arg in sys.argv[1:] if argv is None else argv:
        if not arg.startswith("-"):
            return arg
    return None


def build_parser(argv: list[str] | None = None, full: bool = False) -> argparse.ArgumentParser:
    """The ``marsbullet`` parser; run commands get their flags if ``full`` or named in ``argv``."""
    parser = _Parser(
        prog="marsbullet",
        description="Multi-rover Mars exploration and dust-devil characterisation "
        "(grid and PyBullet bodies, one mission brain).",
    )
    parser.add_argument("--version", action="version", version=f"marsbullet {__version__}")
    selected = _selected(argv)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"marsbullet.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"marsbullet.cli.{name}":
                raise
            continue  # a command not built yet in this checkout
        if name in RUN_SUBCOMMANDS:
            module.register(sub, full or name == selected)
        else:
            module.register(sub)
    return parser


class _Stderr:
    """stderr that never raises: diagnostics must not end a command (a sweep's progress bar on
    a closed or full stderr would otherwise kill it between two committed runs)."""

    def __init__(self, stream: object) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)  # type: ignore[union-attr]
        except (OSError, ValueError, AttributeError):
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()  # type: ignore[union-attr]
        except (OSError, ValueError, AttributeError):
            pass

    def isatty(self) -> bool:
        try:
            return bool(self._stream.isatty())  # type: ignore[union-attr]
        except (OSError, ValueError, AttributeError):
            return False

    def fileno(self) -> int:
        return self._stream.fileno()  # type: ignore[union-attr]

    def __getattr__(self, name: str) -> object:
        return getattr(self._stream, name)


class _ClosedStdout:
    def write(self, text: str) -> int:
        raise OSError(errno.EBADF, "stdout is closed")

    def flush(self) -> None:
        pass


def _on_sigterm(signum: int, frame: object) -> None:
    # SIGTERM unwinds like Ctrl-C, so temporary output files are removed on the way out
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    if not isinstance(sys.stderr, _Stderr):
        sys.stderr = _Stderr(sys.stderr)
    if sys.stdout is None:  # started with fd 1 closed: writes fail as OSError, said in one line
        sys.stdout = _ClosedStdout()
    parser = build_parser(argv)
    try:
        args = parser.parse_args(argv)
    except InputError as exc:  # a flag's value of the wrong shape (raised while parsing)
        sys.stderr.write(f"marsbullet {_selected(argv)}: error: {exc}\n")
        return exc.exit_status
    if not getattr(args, "handler", None):
        parser.print_help(sys.stderr)
        return 2
    if args.command != "sweep" and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _on_sigterm)  # a sweep has its own shutdown (docs/sweeps.md)
    try:
        status = int(args.handler(args) or 0)
        sys.stdout.flush()  # here, where a full stdout is one line, not at interpreter exit
        return status
    except InputError as exc:
        sys.stderr.write(f"marsbullet {args.command}: error: {exc}\n")
        return exc.exit_status
    except KeyboardInterrupt:
        if argv is None and threading.current_thread() is threading.main_thread():
            # the command's own process (not a caller of main()): one line, and a second
            # Ctrl-C must not interrupt the process pool's shutdown at exit
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        sys.stderr.write("interrupted\n")
        return 130
    except OSError as exc:  # the environment, not the code: stdout closed or full, a disk, ...
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        reason = exc.strerror or str(exc) or type(exc).__name__
        sys.stderr.write(f"marsbullet {args.command}: error: {reason}{where}\n")
        with contextlib.suppress(OSError):  # nothing more may reach a broken stdout at exit
            sys.stdout = open(os.devnull, "w")
        return EXIT_INPUT
    finally:
        if args.command != "sweep" and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


if __name__ == "__main__":
    raise SystemExit(main())
