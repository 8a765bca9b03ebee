"""What a run folder holds (docs/training.md): its file names, its config.json and the JSON-lines log.

Faults end in one line naming the file and the reason (issue 14.6): a failed write of config.json
or of a log record raises ``io.errors.OutputFileError``. Neither file is ever left half-written:
config.json is replaced atomically (the one there before stays), and the log only ever holds
complete lines (``JsonlLog.write``).
"""

from __future__ import annotations

import errno
import json
import os
import time
from pathlib import Path
from typing import Any

from pc_from_image.io.atomic import atomic_write_text
from pc_from_image.io.errors import OutputFileError

LAST = "last.pt"  # the latest state: periodic, at the end, on SIGTERM; --resume continues it
BEST = "best.pt"  # the step with the lowest validation score
LOG = "log.jsonl"  # one JSON record per event (start, train, val, checkpoint, end)
CONFIG = "config.json"  # the run's train and model config and its loss weights


def _reason(exc: OSError) -> str:
    return exc.strerror or (os.strerror(exc.errno) if exc.errno else str(exc)) or type(exc).__name__


def write_config(path: Path, config: dict[str, Any]) -> Path:
    """Write the run's config.json (``config`` as indented JSON) atomically; returns the path.

    A failed write (a full disk, no permission) raises OutputFileError naming the file, the run
    folder and the reason; the config.json there before, if any, is unchanged.
    """
    path = Path(path)
    try:
        return atomic_write_text(path, json.dumps(config, indent=1) + "\n")
    except OSError as exc:
        raise OutputFileError(
            path, f"could not write the run's config ({_reason(exc)})", f"free space on the disk of the run folder {path.parent} (or use another --out), then run again"
        ) from None


class JsonlLog:
    """Appends one JSON object per line; rank 0 only (others get a no-op).

    The file only ever holds complete lines: each record is one write of its whole line (a short
    write is finished by more writes), a write that fails (a full disk, Ctrl-C) is cut off again, and
    a partial last line that a killed process left behind is cut off before the next record
    (``read_log`` skips it until then).
    """

    def __init__(self, path: Path, enabled: bool) -> None:
        self.path = path
        self.enabled = enabled

    def write(self, record: dict[str, Any]) -> None:
        """Append ``record`` with the wall-clock time (seconds since the epoch)."""
        if not self.enabled:
            return
        line = (json.dumps({"time": round(time.time(), 3), **record}, sort_keys=True) + "\n").encode("utf-8")
        try:
            with open(self.path, "a+b", buffering=0) as f:  # read too: the last line is checked
                _append_line(f.fileno(), line)
        except OSError as exc:
            # A full disk fails here first (the log grows every few steps); the file names it.
            raise OutputFileError(self.path, f"could not append to the run log ({_reason(exc)})", "free space on its disk, then run again with --resume") from None


def _append_line(fd: int, line: bytes) -> None:
    """Append ``line`` (ending in a newline) to the file open at ``fd`` (O_APPEND) so that the file
    ends on a complete line whatever happens: the file is cut back to its old length if the write
    does not complete, and a last line without its newline found there is cut off first (a record
    cut short) or, when it is whole JSON (a log written by other means), ended with its newline."""
    size = os.fstat(fd).st_size
    if size and os.pread(fd, 1, size - 1) != b"\n":
        end = _last_line_end(fd, size)
        if _is_json(os.pread(fd, size - end, end)):
            line = b"\n" + line
        else:
            os.ftruncate(fd, end)
            size = end
    done = 0
    try:
        while done < len(line):
            n = os.write(fd, line[done:])
            if not n:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            done += n
    except BaseException:
        try:
            os.ftruncate(fd, size)
        except OSError:
            pass  # the error that stopped the write is the one to report
        raise


def _is_json(data: bytes) -> bool:
    try:
        json.loads(data.decode("utf-8"))
    except ValueError:  # UnicodeDecodeError and JSONDecodeError alike
        return False
    return True


def _last_line_end(fd: int, size: int, chunk: int = 1 << 16) -> int:
    """The length of the file's complete lines: just past its last newline (0 if it has none)."""
    end = size
    while end > 0:
        start = max(0, end - chunk)
        block = os.pread(fd, end - start, start)
        cut = block.rfind(b"\n")
        if cut >= 0:
            return start + cut + 1
        end = start
    return 0


def read_log(path: Path) -> list[dict[str, Any]]:
    """The records of a log.jsonl, in order. A last line without its newline that is not valid
    JSON (a record cut short: a run killed mid-write) is skipped; any other bad line raises."""
    *lines, tail = Path(path).read_text(encoding="utf-8").split("\n")
    records = [json.loads(line) for line in lines if line.strip()]
    if tail.strip():
        try:
            records.append(json.loads(tail))
        except json.JSONDecodeError:
            pass
    return records
