"""One error type for bad user input, and the entry-point guard that prints it without a traceback."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator


class IgnavError(ValueError):
    """A problem with the user's input, data or configuration; the message says how to fix it."""


@contextlib.contextmanager
def exit_on_error(on_refusal: Callable[[], None] | None = None) -> Iterator[None]:
    """Turn an IgnavError into `error: <message>` on stderr and exit status 2, after calling
    `on_refusal` (e.g. `ignav.utils.run_dirs.discard_refused_run_dir`)."""
    try:
        yield
    except IgnavError as err:
        if on_refusal is not None:
            on_refusal()
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
