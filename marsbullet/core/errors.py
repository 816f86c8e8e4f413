"""User-facing errors.

Library code raises :class:`InputError` for bad user input; the CLI turns it into one line on
stderr and exit status 2. Library code never prints or exits.
"""

from __future__ import annotations

#: Exit statuses of the ``marsbullet`` command: 0 done; 2 bad input or an environment refused
#: before any work (one line on stderr, nothing lost); 3 partial: the work finished and its
#: results are kept (the record printed, the runs committed), but an output could not be
#: written (a trace, a video; one line on stderr each); 130 interrupted.
EXIT_INPUT = 2
EXIT_PARTIAL = 3


class InputError(ValueError):
    """Bad user input. ``field`` names the offending option, key or file."""

    exit_status = 2

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
