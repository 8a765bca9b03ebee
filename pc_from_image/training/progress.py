"""The terminal progress bar of a run, with the running losses (rank 0, and only when asked for)."""

from __future__ import annotations

# Short names keep the progress line within a terminal; log.jsonl has the full names.
SHORT_NAMES = {"total": "loss", "depth": "dep", "depth_l1": "dl1", "depth_grad": "dgr", "center": "ctr", "chamfer": "cd", "keypoint_chamfer": "kcd",
               "delta": "dlt", "confidence": "conf", "partial_to_full": "Ld", "projection": "Lp", "coverage": "cov", "source": "src"}


class Progress:
    """A rich progress bar over the run's steps; every method is a no-op when disabled."""

    def __init__(self, enabled: bool, total: int, start: int, console=None) -> None:
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.bar = Progress(
            TextColumn("[bold]train"),
            BarColumn(bar_width=20),
            MofNCompleteColumn(),
            TextColumn("{task.fields[losses]}"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=console or Console(stderr=True),
        )
        self.task = self.bar.add_task("steps", total=total, completed=start, losses="")
        self.bar.start()

    def update(self, step: int, losses: dict[str, float]) -> None:
        if self.bar is not None:
            text = " ".join(f"{SHORT_NAMES.get(k, k)} {v:.3g}" for k, v in losses.items())
            self.bar.update(self.task, completed=step, losses=text)

    def print(self, text: str) -> None:
        if self.bar is not None:
            self.bar.console.print(text)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
