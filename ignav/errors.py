"""One error type for bad user input, and the entry-point guard that prints it without a traceback."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator


class IgnavError(ValueError):
    """A problem with the user's input, data or configuration; the message says how to fix it."""


@contextlib.contextmanager
def exit_on_error() -> Iterator[None]:
    """Turn an IgnavError into `error: <message>` on stderr and exit status 2."""
    try:
        yield
    except IgnavError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
