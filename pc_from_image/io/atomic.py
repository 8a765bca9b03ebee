"""Atomic file writes: nothing is ever left half-written under its final name.

A writer gets a temporary path in the *same* directory as the target (so the final
``os.replace`` is a rename on one file system, which POSIX and Windows make atomic) and
with the same suffix (so writers that pick the format from the name, such as
``cv2.imwrite`` or ``np.savez``, still do the right thing). On success the temporary file
is flushed to disk and renamed onto the target; on any exception it is deleted and the
target is untouched.

Flushing (fsync of the file and of its directory) makes a finished file survive a power
loss, at about 1 ms per fsync on a local disk: twelve per reconstructed photo, a third of its
write time. ``durability(False)`` turns it off for the writes inside the block (the
reconstruct outputs, unless ``--fsync``); the rename alone still guarantees that a killed
process leaves either the old file or the complete new one, never a partial one.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

TEMP_MARKER = ".tmp"
"""Every temporary name is ``.<target name>.<random>.tmp<suffix>``: hidden, and easy to spot."""


_DURABLE: ContextVar[bool] = ContextVar("pcfi_durable_writes", default=True)


@contextmanager
def durability(flush: bool) -> Iterator[None]:
    """Within the block (this thread / context), atomic writes fsync (True) or only rename (False)."""
    token = _DURABLE.set(bool(flush))
    try:
        yield
    finally:
        _DURABLE.reset(token)


def _default_file_mode() -> int:
    # mkstemp creates 0o600 files; a finished output should get the mode open() would give it.
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` if the block succeeds.

    The temporary file already exists (empty) when the block starts; writers may overwrite
    or replace it. If the block raises, the temporary file is removed and the exception
    propagates; an existing file at ``path`` is left as it was.

    Raises FileNotFoundError if the parent directory of ``path`` does not exist.
    """
    final = Path(path)
    if final.is_dir():
        raise IsADirectoryError(f"{final}: is a directory; give a file name to write to")
    fd, tmp_name = tempfile.mkstemp(
        dir=final.parent, prefix=f".{final.name}.", suffix=f"{TEMP_MARKER}{final.suffix}"
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        os.chmod(tmp, _default_file_mode())
        yield tmp
        durable = _DURABLE.get()
        if durable:
            _fsync_path(tmp)
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if durable:
        _fsync_directory(final.parent)


def _fsync_directory(directory: Path) -> None:
    # Makes the rename itself durable; not possible (nor needed) on every platform.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``Path(path)``."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8 by default); returns ``Path(path)``."""
    return atomic_write_bytes(path, text.encode(encoding))
