"""One-line user-facing errors: a file, a reason, a fix; never a traceback."""

from __future__ import annotations

import sys

import typer


def fail(message: str, exit_code: int = 2) -> "typer.Exit":
    """Print `error: message` on stderr and return the Exit to raise."""
    print(f"error: {message}", file=sys.stderr)
    return typer.Exit(code=exit_code)
