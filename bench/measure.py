"""Run a command as a child process and measure it: wall time and the child's own peak RSS.

The peak comes from os.wait4 on that one child (Linux: ru_maxrss of the child and of the
descendants it waited for, in KiB), so it is per command, unlike getrusage(RUSAGE_CHILDREN),
which keeps the largest child of the whole parent's lifetime. Linux also counts the child's forked
copy of the parent before exec, so the parent must be small: `python -m bench` does not import
torch in the runner (the peak of a child is never below the runner's own RSS).
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Measured:
    """returncode (negative: killed by that signal); wall_s; peak_rss_mb (MiB); timed_out; output
    tail (stdout + stderr, last 4000 characters)."""

    returncode: int
    wall_s: float
    peak_rss_mb: float
    timed_out: bool
    output: str


def run_measured(cmd: list[str], cwd: Path | None = None, env: dict | None = None, timeout_s: float | None = None) -> Measured:
    """Run cmd to completion (output to a temp file, so a chatty child never blocks) and measure it.
    On timeout the child's whole process group (its own session) is killed."""
    if not cmd:
        raise ValueError("cmd must be a non-empty list")
    with tempfile.TemporaryFile(mode="w+b") as log:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)
        timed_out = threading.Event()

        def _kill() -> None:
            timed_out.set()
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

        timer = threading.Timer(timeout_s, _kill) if timeout_s else None
        if timer:
            timer.start()
        try:
            _, status, usage = os.wait4(proc.pid, 0)
        finally:
            if timer:
                timer.cancel()
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)  # reaped by wait4; tell Popen
        log.seek(0)
        out = log.read().decode("utf-8", "replace")[-4000:]
    return Measured(proc.returncode, wall, usage.ru_maxrss / 1024.0, timed_out.is_set(), out)


def self_peak_rss_mb() -> float:
    """Peak RSS of this process so far (MiB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
