"""What a run folder holds (docs/training.md): its file names and the JSON-lines log."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from pc_from_image.io.errors import OutputFileError

LAST = "last.pt"  # the latest state: periodic, at the end, on SIGTERM; --resume continues it
BEST = "best.pt"  # the step with the lowest validation score
LOG = "log.jsonl"  # one JSON record per event (start, train, val, checkpoint, end)
CONFIG = "config.json"  # the run's train and model config and its loss weights


class JsonlLog:
    """Appends one JSON object per line; rank 0 only (others get a no-op)."""

    def __init__(self, path: Path, enabled: bool) -> None:
        self.path = path
        self.enabled = enabled

    def write(self, record: dict[str, Any]) -> None:
        """Append ``record`` with the wall-clock time (seconds since the epoch)."""
        if not self.enabled:
            return
        line = json.dumps({"time": round(time.time(), 3), **record}, sort_keys=True) + "\n"
        try:
            with open(self.path, "a", encoding="utf-8") as f:
                f.write(line)
        except OSError as exc:
            # A full disk fails here first (the log grows every few steps); the file names it.
            reason = exc.strerror or type(exc).__name__
            raise OutputFileError(self.path, f"could not append to the run log ({reason})", "free space on its disk, then run again with --resume") from None
