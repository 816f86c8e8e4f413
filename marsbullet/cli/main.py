"""``marsbullet`` entry point.

Subcommands live in their own modules (``marsbullet.cli.<name>``) exposing
``register(subparsers)``; handlers return an exit status. User errors (:class:`InputError`)
become one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from marsbullet import __version__
from marsbullet.core.errors import InputError

SUBCOMMANDS = ("explore", "anomaly", "reproduce", "sweep", "report", "drive", "render")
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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser(argv)
    try:
        args = parser.parse_args(argv)
    except InputError as exc:  # a flag's value of the wrong shape (raised while parsing)
        sys.stderr.write(f"marsbullet {_selected(argv)}: error: {exc}\n")
        return exc.exit_status
    if not getattr(args, "handler", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.handler(args) or 0)
    except InputError as exc:
        sys.stderr.write(f"marsbullet {args.command}: error: {exc}\n")
        return exc.exit_status
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
