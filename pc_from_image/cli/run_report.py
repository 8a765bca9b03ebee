"""Run a training-like loop and print its one-line outcome (shared by `pcfi train` and `pcfi finetune`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from pc_from_image.cli.errors import fail


def run_and_report(run: Callable[..., Any], cfg: Any, label: str, best_label: Callable[[dict], str]) -> None:
    """run(cfg, console=...) -> result with .step, .metrics["best"], .is_main; errors become one line."""
    from rich.console import Console

    console = Console(stderr=True)
    try:
        result = run(cfg, console=console)
    except (ValueError, FileNotFoundError) as exc:
        raise fail(" ".join(str(exc).split())) from None
    out = Path(cfg.out)
    best = result.metrics.get("best") or {}
    line = f"{label}: step {result.step} -> {out / 'last.pt'}"
    if best.get("score") is not None:
        line += f"; best {best_label(best)} {best['score']:.5g} at step {best['step']} ({out / 'best.pt'})"
    if result.is_main:
        console.print(line)
    if result.stopped and result.stopped.startswith("SIGTERM"):
        # 128 + SIGTERM, as a shell reports a process the signal ended: the run did not finish.
        console.print(f"{label}: stopped by {result.stopped}")
        raise SystemExit(143)
