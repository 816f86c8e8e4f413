"""User-facing errors.

Library code raises :class:`InputError` for bad user input; the CLI turns it into one line on
stderr and exit status 2. Library code never prints or exits.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input. ``field`` names the offending option, key or file."""

    exit_status = 2

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
