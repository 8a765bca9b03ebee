"""Errors raised when a file cannot be used or written: one line naming the file, the reason, the fix."""

from __future__ import annotations

import os
from pathlib import Path


class InputFileError(ValueError):
    """A file that cannot be read as what was asked for.

    ``str(error)`` is one line: ``<path>: <reason>; <fix>``. The parts are kept as
    attributes (``path``, ``reason``, ``fix``) for callers that format their own message.
    """

    def __init__(self, path: str | os.PathLike[str], reason: str, fix: str) -> None:
        self.path = Path(path)
        self.reason = _one_line(reason)
        self.fix = _one_line(fix)
        super().__init__(f"{self.path}: {self.reason}; {self.fix}")


class OutputFileError(Exception):
    """A file that could not be written (a full disk, no permission).

    ``str(error)`` is one line: ``<path>: <reason>; <fix>``, with the parts kept as attributes
    (``path``, ``reason``, ``fix``), as InputFileError's.
    """

    def __init__(self, path: str | os.PathLike[str], reason: str, fix: str) -> None:
        self.path = Path(path)
        self.reason = _one_line(reason)
        self.fix = _one_line(fix)
        super().__init__(f"{self.path}: {self.reason}; {self.fix}")


class CloudFileError(InputFileError):
    """A point-cloud file that is missing, unreadable, empty, a mesh, or holds non-finite points."""


class DepthFileError(InputFileError):
    """A depth PNG that is missing, not 16-bit, or lacks the metric scale."""


def _one_line(text: str) -> str:
    # Messages from third-party readers can span lines; the CLI promises exactly one.
    return " ".join(str(text).split())
