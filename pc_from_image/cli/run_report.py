"""Run a training-like loop and print its one-line outcome (shared by `pcfi train` and `pcfi finetune`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from pc_from_image.cli.errors import fail
from pc_from_image.io.errors import OutputFileError


def run_and_report(run: Callable[..., Any], cfg: Any, label: str, best_label: Callable[[dict], str]) -> None:
    """run(cfg, console=...) -> result with .step, .metrics["best"], .is_main; errors become one line.

    One line, exit code 2, no traceback: a bad option or input file (ValueError, InputFileError:
    a damaged data or checkpoint file), a file that cannot be written (OutputFileError: a checkpoint
    on a full disk) and any other OSError (log.jsonl or config.json on a full disk), named by its file.
    """
    from rich.console import Console

    console = Console(stderr=True)
    try:
        result = run(cfg, console=console)
    except (ValueError, OutputFileError) as exc:
        raise fail(" ".join(str(exc).split())) from None
    except OSError as exc:
        raise fail(_os_error_line(exc, Path(cfg.out))) from None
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


def _os_error_line(exc: OSError, out: Path) -> str:
    """"<file>: <reason>" for an OSError (the run folder when it names no file)."""
    if isinstance(exc, FileNotFoundError) or not exc.strerror:
        return " ".join(str(exc).split())  # FileNotFoundError's text already names the file, as before
    return f"{exc.filename or out}: {exc.strerror}"
