"""Which code produced a report: package version and git commit (when the package is a checkout)."""

from __future__ import annotations

import subprocess
from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def git_commit(path: Path = _PACKAGE_DIR) -> dict[str, object] | None:
    """{"hash": HEAD, "dirty": tracked files modified} of the git checkout holding ``path``; None if
    there is no git or no checkout (an installed wheel)."""
    try:
        head = subprocess.run(["git", "-C", str(path), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        status = subprocess.run(
            ["git", "-C", str(path), "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return {"hash": head.stdout.strip(), "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}
