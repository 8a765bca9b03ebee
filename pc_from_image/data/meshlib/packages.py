"""The Debian packages the mesh library is made from: found in --from, in the cache, or fetched.

Nothing is installed: `apt-get download NAME` fetches the .deb into DIR/cache (as any user) and
`dpkg -x` unpacks it into DIR/cache/unpacked/NAME (through a temp folder renamed at the end, so
a half-unpacked tree never looks complete). An unpacked tree is recognised by its
usr/share/doc/NAME folder, which dpkg -x always creates.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

SOURCE_PACKAGES = {
    "sweethome3d": "sweethome3d-furniture",
    "torcs": "torcs-data",
    "flightgear": "flightgear-data-ai",
}
# assimp converts AC3D; its library and the libraries that one links to are not in a stock image
ASSIMP_PACKAGES = ("assimp-utils", "libassimp5", "libdraco7", "libminizip1")


class PackageUnavailable(RuntimeError):
    """A package is neither in --from / the cache nor fetchable; the message is one line with the fix."""


@dataclass(frozen=True)
class PackageTree:
    """An unpacked package: root holds usr/..., deb is the file it came from (None: given unpacked)."""

    name: str
    root: Path
    deb: Path | None

    @property
    def copyright_file(self) -> Path:
        return self.root / "usr/share/doc" / self.name / "copyright"


def _is_tree(folder: Path, name: str) -> bool:
    return (folder / "usr/share/doc" / name).is_dir()


def _debs_in(folder: Path, name: str) -> list[Path]:
    return sorted(folder.glob(f"{name}_*.deb"))


def _unpack(deb: Path, dest: Path) -> None:
    if shutil.which("dpkg-deb") is None and shutil.which("dpkg") is None:
        raise PackageUnavailable(f"{deb}: dpkg is not installed, so the .deb cannot be unpacked; unpack it elsewhere (dpkg -x) and pass the folder with --from")
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent))
    tool = ["dpkg-deb", "-x"] if shutil.which("dpkg-deb") else ["dpkg", "-x"]
    proc = subprocess.run([*tool, str(deb), str(tmp)], capture_output=True, text=True)
    if proc.returncode != 0:
        shutil.rmtree(tmp, ignore_errors=True)
        last = (proc.stderr.strip().splitlines() or ["no message"])[-1]
        raise PackageUnavailable(f"{deb}: dpkg -x failed ({last}); the file is damaged, delete it and re-run to fetch it again")
    if dest.exists():
        shutil.rmtree(dest)
    tmp.rename(dest)


def _download(name: str, cache: Path) -> Path:
    if shutil.which("apt-get") is None:
        raise PackageUnavailable(
            f"{name}: apt-get is not installed here; download {name}_*.deb elsewhere (apt-get download {name}) and pass its folder with --from"
        )
    cache.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(["apt-get", "download", name], cwd=cache, capture_output=True, text=True)
    debs = _debs_in(cache, name)
    if proc.returncode != 0 or not debs:
        errors = [line for line in proc.stderr.splitlines() if line.startswith("E:")] or proc.stderr.strip().splitlines() or ["no message"]
        raise PackageUnavailable(
            f"apt-get download {name} failed ({errors[-1].strip()}); check the network and apt sources (apt-get update), "
            "or pass --from DIR with the .deb files"
        )
    return debs[-1]


def locate_package(name: str, cache: Path, sources: list[Path] | None = None) -> PackageTree:
    """The unpacked tree of package `name`.

    sources (--from): .deb files or folders holding .deb files, unpacked trees, or folders of
    unpacked trees; nothing is fetched then. Without sources: DIR/cache/unpacked/NAME if
    complete, else a .deb in DIR/cache unpacked there, else `apt-get download`.
    """
    unpacked = cache / "unpacked" / name
    if sources is not None:
        for src in sources:
            src = Path(src)
            if src.is_file() and src.name.startswith(f"{name}_") and src.suffix == ".deb":
                candidates = [src]
            elif src.is_dir():
                for folder in (src, *sorted(p for p in src.iterdir() if p.is_dir())):
                    if _is_tree(folder, name):
                        return PackageTree(name, folder, None)
                candidates = _debs_in(src, name)
            else:
                candidates = []
            if candidates:
                if not _is_tree(unpacked, name):
                    _unpack(candidates[-1], unpacked)
                return PackageTree(name, unpacked, candidates[-1])
        listed = ", ".join(str(s) for s in sources)
        raise PackageUnavailable(f"{name}: no {name}_*.deb or unpacked tree (usr/share/doc/{name}) in --from {listed}; add it or leave out its source")
    debs = _debs_in(cache, name)
    if _is_tree(unpacked, name):
        return PackageTree(name, unpacked, debs[-1] if debs else None)
    deb = debs[-1] if debs else _download(name, cache)
    _unpack(deb, unpacked)
    return PackageTree(name, unpacked, deb)
