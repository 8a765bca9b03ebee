"""The installed `pcfi` console script, run as a real subprocess, and the import-light CLI."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pc_from_image import __version__
from pc_from_image.io.clouds import save_cloud


def _pcfi() -> str:
    beside = Path(sys.executable).parent / "pcfi"
    found = str(beside) if beside.exists() else shutil.which("pcfi")
    if found is None:
        pytest.fail("console script `pcfi` is not installed; run `make test` (pip install -e .)")
    return found


def _env():
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # the installed package must work on its own
    return env


def test_console_script_version_and_compare(tmp_path):
    pcfi = _pcfi()
    out = subprocess.run([pcfi, "--version"], capture_output=True, text=True, timeout=60, env=_env())
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"pcfi {__version__}"

    rng = np.random.default_rng(0)
    a = save_cloud(tmp_path / "a.ply", rng.normal(size=(64, 3)))
    b = save_cloud(tmp_path / "b.ply", rng.normal(size=(64, 3)))
    out = subprocess.run([pcfi, "compare", str(a), str(b), "--json"], capture_output=True, text=True, timeout=120, env=_env())
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert "scaled" in result

    out = subprocess.run([pcfi, "compare", str(a), str(tmp_path / "missing.ply")], capture_output=True, text=True, timeout=120, env=_env())
    assert out.returncode == 2
    assert out.stderr.strip() == f"error: {tmp_path / 'missing.ply'}: no such file; check the path"
    assert "Traceback" not in out.stderr


def test_cli_app_import_does_not_import_torch():
    code = "import sys, pc_from_image.cli.app; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
