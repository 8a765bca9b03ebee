"""The `pcfi` command as a user runs it, each run a fresh process: `pcfi --help`, one photo from a
cold start to files written, and a folder of photos (I/O included).

Wall time is from spawning the process to its exit (bench/measure.py); peak memory is the peak
RSS of that pcfi process (os.wait4). Inputs are examples/ (photos + masks) and the shipped
the shipped default weights; outputs go to the harness's scratch folder.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import sys
from pathlib import Path

from bench.machine import REPO
from bench.measure import Measured, run_measured
from bench.rows import make_row
from pc_from_image.inference.weights import SHIPPED_WEIGHTS

EXAMPLES = REPO / "examples"
WEIGHTS = REPO / SHIPPED_WEIGHTS  # what `pcfi reconstruct` uses by default
SCOPE = "peak RSS of the pcfi process (os.wait4), largest over the runs"


def pcfi_command() -> list[str]:
    """The installed `pcfi` script beside this interpreter, else `python -m pc_from_image`."""
    script = Path(sys.executable).with_name("pcfi")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "pc_from_image"]


def child_env(threads: int) -> dict:
    """The environment of every pcfi run: torch / OpenMP threads pinned to the harness's setting."""
    env = dict(os.environ)
    env.update(OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    env.pop("PCFI_WEIGHTS", None)
    return env


def example_photos() -> list[Path]:
    """examples/*.jpg that have a mask in examples/masks/ (sorted)."""
    photos = [p for p in sorted(EXAMPLES.glob("*.jpg")) if (EXAMPLES / "masks" / f"{p.stem}.png").is_file()]
    if not photos:
        raise FileNotFoundError(f"{EXAMPLES}: no photo with a mask in masks/")
    return photos


def _checked(m: Measured, what: str) -> Measured:
    if m.returncode != 0:
        raise RuntimeError(f"{what} exited {m.returncode}{' (timed out)' if m.timed_out else ''}: {m.output[-800:]}")
    return m


def help_rows(ctx) -> list[dict]:
    """`pcfi --help` wall time: median of 5 fresh processes (quick: 2)."""
    runs = [_checked(run_measured(pcfi_command() + ["--help"], cwd=REPO, env=child_env(ctx.threads), timeout_s=60), "pcfi --help")
            for _ in range(2 if ctx.quick else 5)]
    walls = [m.wall_s for m in runs]
    return [make_row("cold_start.help_s", "pcfi --help", statistics.median(walls), "s", ctx.threads, repeats=len(runs),
                     notes=f"min {min(walls):.3f} s, max {max(walls):.3f} s", peak_rss_mb=max(m.peak_rss_mb for m in runs), peak_scope=SCOPE)]


def reconstruct_cmd(inputs: Path, out: Path) -> list[str]:
    return pcfi_command() + ["reconstruct", str(inputs), "--out", str(out), "--weights", str(WEIGHTS), "--device", "cpu"]


def one_image_rows(ctx) -> list[dict]:
    """`pcfi reconstruct examples/<photo> --out tmp`, cold process to files written, and a bare
    `python -c "import torch"` run just before each, in the same harness run (so both see the same
    machine and load): medians of 3 pairs (quick: 1), and their ratio, the cold-start overhead of
    everything pcfi does beyond importing torch."""
    photos = example_photos()
    photo = next((p for p in photos if p.stem == "chair"), photos[0])  # the README demo's photo
    env = child_env(ctx.threads)
    runs, torch_runs = [], []
    for r in range(1 if ctx.quick else 3):
        torch_runs.append(_checked(run_measured([sys.executable, "-c", "import torch"], cwd=REPO, env=env, timeout_s=300), "import torch"))
        out = ctx.scratch / f"one-{r}"
        m = _checked(run_measured(reconstruct_cmd(photo, out), cwd=REPO, env=env, timeout_s=300), "pcfi reconstruct")
        if not (out / f"{photo.stem}.json").is_file():
            raise RuntimeError(f"pcfi reconstruct {photo} wrote no sidecar into {out}")
        runs.append(m)
        shutil.rmtree(out, ignore_errors=True)
    walls = [m.wall_s for m in runs]
    torch_walls = [m.wall_s for m in torch_runs]
    one, bare = statistics.median(walls), statistics.median(torch_walls)
    return [
        make_row("cold_start.one_image_s", f"pcfi reconstruct {photo.relative_to(REPO)} (cold process, files written)",
                 one, "s", ctx.threads, repeats=len(runs),
                 notes=f"weights {WEIGHTS.relative_to(REPO)}; mask examples/masks/{photo.stem}.png; --device cpu",
                 peak_rss_mb=max(m.peak_rss_mb for m in runs), peak_scope=SCOPE),
        make_row("cold_start.import_torch_s", 'python -c "import torch" (cold process, the reference)', bare, "s", ctx.threads,
                 repeats=len(torch_runs), notes=f"min {min(torch_walls):.3f} s, max {max(torch_walls):.3f} s; run before each pcfi run",
                 peak_rss_mb=max(m.peak_rss_mb for m in torch_runs), peak_scope="peak RSS of the python process (os.wait4)"),
        make_row("cold_start.one_image_over_torch", "cold pcfi reconstruct / bare import torch, same harness run", one / bare, "x",
                 ctx.threads, repeats=len(runs), notes=f"median {one:.2f} s / median {bare:.2f} s, runs interleaved"),
    ]


def make_folder(root: Path, count: int) -> Path:
    """root/img_000.jpg ... with root/masks/img_000.png: the example photos (EXIF kept) and masks, cycled."""
    photos = example_photos()
    (root / "masks").mkdir(parents=True, exist_ok=True)
    for i in range(count):
        src = photos[i % len(photos)]
        shutil.copyfile(src, root / f"img_{i:03d}.jpg")
        shutil.copyfile(EXAMPLES / "masks" / f"{src.stem}.png", root / "masks" / f"img_{i:03d}.png")
    return root


def sidecar_seconds(out: Path) -> tuple[int, float]:
    """(sidecars found, sum of their prepare + inference + write seconds)."""
    n, total = 0, 0.0
    for path in out.rglob("*.json"):
        timings = json.loads(path.read_text()).get("timings_s")
        if timings:
            n += 1
            total += sum(float(timings.get(k, 0.0)) for k in ("prepare", "inference", "write"))
    return n, total


def folder_rows(ctx) -> list[dict]:
    """`pcfi reconstruct FOLDER --out tmp` on 100 photos (quick: 8, one batch): images/s from the whole
    command's wall time, and the marginal rate against an 8-photo folder, (100 - 8) / (wall_100 -
    wall_8), in which process start, imports and the model load cancel. (The sidecars' per-photo
    seconds no longer add up to a wall time: a batch is written while the next one runs.)
    Median of 3 runs each (quick: 1, no marginal row)."""
    count = 8 if ctx.quick else 100
    sizes = (count,) if ctx.quick else (count, 8)
    walls: dict[int, list[float]] = {n: [] for n in sizes}
    runs = []
    for n_photos in sizes:
        folder = make_folder(ctx.scratch / f"folder{n_photos}", n_photos)
        for r in range(1 if ctx.quick else 3):
            out = ctx.scratch / f"folder-out-{n_photos}-{r}"
            m = _checked(run_measured(reconstruct_cmd(folder, out), cwd=REPO, env=child_env(ctx.threads), timeout_s=900), "pcfi reconstruct FOLDER")
            n, _ = sidecar_seconds(out)
            if n != n_photos:
                raise RuntimeError(f"pcfi reconstruct {folder} wrote {n} sidecars for {n_photos} photos")
            walls[n_photos].append(m.wall_s)
            runs.append(m)
            shutil.rmtree(out, ignore_errors=True)
    wall = statistics.median(walls[count])
    common = dict(repeats=len(walls[count]), peak_rss_mb=max(m.peak_rss_mb for m in runs), peak_scope=SCOPE)
    batch = "default --batch-size 16"
    rows = [make_row("folder.img_per_s", f"pcfi reconstruct FOLDER ({count} photos), whole command", count / wall, "img/s", ctx.threads,
                     notes=f"wall {wall:.2f} s incl. start-up, model load, I/O; {batch}", **common)]
    if len(sizes) > 1:
        small = statistics.median(walls[8])
        rows.append(make_row("folder.img_per_s_no_load", "same, marginal rate (start-up and model load cancel)", (count - 8) / (wall - small),
                             "img/s", ctx.threads, notes=f"({count} - 8) / ({wall:.2f} s - {small:.2f} s of an 8-photo folder)", **common))
    return rows
