"""What every benchmark row records about the machine it ran on, and where the repository is.

Nothing here imports torch: the torch version is read from the installed package's metadata so
that the cold-start benchmarks can describe the machine without paying for the import.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def cpu_model() -> str:
    """The first `model name` of /proc/cpuinfo, else platform.processor() ('' if neither)."""
    try:
        with open("/proc/cpuinfo") as f:
            return next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        return platform.processor() or ""


def package_version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def load_1min() -> float | None:
    return round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None


def machine(threads: int | None) -> dict:
    """{cpu, cores, torch_threads, load_1min, torch, numpy}; load is read now (once per row)."""
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "torch_threads": threads,
        "load_1min": load_1min(),
        "torch": package_version("torch"),
        "numpy": package_version("numpy"),
    }


def git_commit(repo: Path = REPO) -> dict:
    """{"commit": short hash or None, "dirty": tracked files differ from HEAD (None outside git)}."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=repo, capture_output=True, text=True, timeout=10)
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    if head.returncode != 0:
        return {"commit": None, "dirty": None}
    return {"commit": head.stdout.strip(), "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}


def write_json(path: Path, obj: object) -> Path:
    """Write obj as indented JSON atomically (temp file in the same folder, then rename)."""
    import json

    from pc_from_image.io.atomic import atomic_write_text

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(obj, indent=2) + "\n")
    return path
