"""AC3D (.ac / TORCS .acc) -> OBJ + MTL with the `assimp` command of Debian's assimp-utils.

trimesh does not read AC3D and the project does not parse it itself. The command is the
system's `assimp` if on PATH, else the one unpacked from assimp-utils (+ its libraries) into the
cache, run with LD_LIBRARY_PATH pointing at the unpacked libraries. PCFI_ASSIMP=/path/to/assimp
names one explicitly (tests use it; its libraries are looked for in <prefix>/lib and
<prefix>/lib/<multiarch> for <prefix>/bin/assimp).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

ENV_VAR = "PCFI_ASSIMP"


@dataclass(frozen=True)
class Assimp:
    """binary: the assimp executable; lib_dirs: folders added to LD_LIBRARY_PATH."""

    binary: Path
    lib_dirs: tuple[Path, ...] = ()

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        if self.lib_dirs:
            extra = os.pathsep.join(str(d) for d in self.lib_dirs)
            env["LD_LIBRARY_PATH"] = extra + (os.pathsep + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
        return env

    def convert(self, source: Path, out_obj: Path, timeout_s: float = 120.0) -> None:
        """Write out_obj (+ its .mtl beside it); ValueError naming the file when assimp fails."""
        try:
            proc = subprocess.run(
                [str(self.binary), "export", str(source), str(out_obj)],
                capture_output=True, text=True, env=self.env(), timeout=timeout_s,
            )
        except subprocess.TimeoutExpired:
            raise ValueError(f"{source}: assimp export took over {timeout_s:.0f} s") from None
        if proc.returncode != 0 or not out_obj.is_file():
            lines = [line for line in (proc.stdout + proc.stderr).splitlines() if line.strip()]
            raise ValueError(f"{source}: assimp export failed ({lines[-1].strip() if lines else 'no message'})")


def _lib_dirs(prefix: Path) -> tuple[Path, ...]:
    """prefix/lib/<multiarch> and prefix/lib (prefix: the folder holding bin/ and lib/, e.g. <tree>/usr)."""
    lib = prefix / "lib"
    return tuple(sorted(p for p in lib.glob("*-linux-gnu") if p.is_dir())) + ((lib,) if lib.is_dir() else ())


def find_assimp(unpacked_roots: list[Path] = ()) -> Assimp | None:
    """PCFI_ASSIMP, else `assimp` on PATH, else usr/bin/assimp of the unpacked trees (assimp-utils
    first, then its libraries' packages, all on LD_LIBRARY_PATH); None if none of them has it."""
    named = os.environ.get(ENV_VAR)
    if named:
        binary = Path(named)
        if not binary.is_file():
            raise ValueError(f"{ENV_VAR}={named}: no such file; point it at the assimp executable or unset it")
        return Assimp(binary, _lib_dirs(binary.parent.parent))  # <prefix>/bin/assimp
    on_path = shutil.which("assimp")
    if on_path:
        return Assimp(Path(on_path))
    binaries = [r / "usr/bin/assimp" for r in unpacked_roots if (r / "usr/bin/assimp").is_file()]
    if not binaries:
        return None
    return Assimp(binaries[0], tuple(d for r in unpacked_roots for d in _lib_dirs(r / "usr")))
