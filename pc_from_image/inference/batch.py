"""Reconstruct many photos with one loaded model: prepare, batch, write; one failure never stops the rest."""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from pc_from_image.inference.inputs import Job
from pc_from_image.inference.outputs import OutputOptions, OutputWriteError, is_complete, output_paths, write_outputs
from pc_from_image.inference.reconstructor import Reconstructor
from pc_from_image.io.errors import InputFileError
from pc_from_image.preprocess.prepare import FocalOptions, Note, Prepared

STATUSES = ("ok", "failed", "skipped")


@dataclass
class Outcome:
    """What happened to one job: status "ok" | "failed" | "skipped"; message: one line (failures);
    sidecar: the written sidecar path (ok); notes: remarks about the input (ok)."""

    job: Job
    status: str
    message: str = ""
    sidecar: Path | None = None
    notes: list[Note] = field(default_factory=list)


class Interrupted(Exception):
    """Ctrl-C during run_jobs: the photos finished before it (their files complete) and how many were left."""

    def __init__(self, outcomes: list[Outcome], total: int) -> None:
        self.outcomes = outcomes
        self.total = total
        self.written = sum(o.status == "ok" for o in outcomes)
        self.left = total - len(outcomes)
        super().__init__(f"interrupted: {self.written} written, {self.left} left")


def one_line(text: str) -> str:
    return " ".join(str(text).split())


def _failure(job: Job, exc: BaseException) -> str:
    if isinstance(exc, (InputFileError, OutputWriteError)):
        return one_line(str(exc))  # already starts with the file
    if isinstance(exc, (ValueError, OSError)):
        return one_line(f"{job.image}: {exc}")
    return one_line(f"{job.image}: internal error ({type(exc).__name__}: {exc}); please report it")


def run_jobs(
    jobs: list[Job],
    reconstructor: Reconstructor,
    out_dir: Path,
    focal: FocalOptions,
    options: OutputOptions,
    skip_existing: bool = False,
    on_outcome: Callable[[Outcome], None] | None = None,
) -> list[Outcome]:
    """Every job once, batched by reconstructor.batch_size; returns the outcomes in job order.

    A batch's outputs are written by one writer thread while the main thread prepares the next
    batch and runs the model on it (the writing is PNG / PLY encoding and file I/O, which
    overlaps the forward pass). on_outcome is called in the main thread as each job finishes
    (written photos are reported as soon as their files are, checked before every photo), in
    job order except that failures before the model (unreadable photo, bad mask) come at once.

    KeyboardInterrupt: the photos already through the network are written, then Interrupted is
    raised with the outcomes so far; the rest are not started.
    """
    outcomes: dict[int, Outcome] = {}
    writing: list[tuple[int, Future]] = []

    def _done(index: int, outcome: Outcome) -> None:
        outcomes[index] = outcome
        if on_outcome is not None:
            on_outcome(outcome)

    def _drain(finished_only: bool = False) -> None:
        while writing and (not finished_only or writing[0][1].done()):
            index, future = writing.pop(0)
            _done(index, future.result())

    def _write(job: Job, prep: Prepared, result) -> Outcome:
        try:
            write_outputs(out_dir, job.stem, prep, result, options, reconstructor.info, reconstructor.device, input_label=str(job.image))
        except Exception as exc:  # noqa: BLE001 - reported as one line, the batch goes on
            return Outcome(job, "failed", _failure(job, exc))
        return Outcome(job, "ok", sidecar=output_paths(out_dir, job.stem, options.formats, options.save_mask)["sidecar"], notes=list(prep.notes))

    pending: list[tuple[int, Job, Prepared]] = []

    def _flush(writer: ThreadPoolExecutor) -> None:
        if not pending:
            return
        items = [p for _, _, p in pending]
        try:
            results = reconstructor.run(items)
        except Exception:  # noqa: BLE001 - retry one by one so one bad photo fails alone
            results = []
            for p in items:
                try:
                    results.extend(reconstructor.run([p]))
                except Exception as exc:  # noqa: BLE001
                    results.append(exc)
        _drain()  # at most one batch is being written while the next one runs
        for (index, job, prep), result in zip(pending, results):
            if isinstance(result, BaseException):
                _done(index, Outcome(job, "failed", _failure(job, result)))
            else:
                writing.append((index, writer.submit(_write, job, prep, result)))
        pending.clear()

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="pcfi-write") as writer:
        writer.submit(_import_writers, options.formats)  # the writers' imports beside the first batch
        try:
            for index, job in enumerate(jobs):
                _drain(finished_only=True)
                if job.error is not None:
                    _done(index, Outcome(job, "failed", one_line(job.error)))
                    continue
                if skip_existing and is_complete(out_dir, job.stem, options.formats, options.save_mask):
                    _done(index, Outcome(job, "skipped", f"{job.image}: outputs exist"))
                    continue
                try:
                    prepared = reconstructor.prepare(job.image, job.mask, focal)
                except Exception as exc:  # noqa: BLE001 - one line per bad photo, the others continue
                    _done(index, Outcome(job, "failed", _failure(job, exc)))
                    continue
                pending.append((index, job, prepared))
                if len(pending) >= reconstructor.batch_size:
                    _flush(writer)
            _flush(writer)
            _drain()
        except KeyboardInterrupt:
            # Photos whose network output exists (at most one batch, handed to the writer) are
            # still written: that takes milliseconds, and it makes "N written" exact. A second
            # Ctrl-C while they are written stops at once (no file is ever left half: io.atomic).
            pending.clear()
            _drain()
            raise Interrupted([outcomes[i] for i in sorted(outcomes)], len(jobs)) from None
    return [outcomes[i] for i in sorted(outcomes)]


def _import_writers(formats: tuple[str, ...]) -> None:
    if set(formats) - {"ply", "npz"}:  # OBJ and GLB are trimesh's (binary PLY is point-cloud-utils')
        import trimesh  # noqa: F401

    import pc_from_image.io.clouds  # noqa: F401
    import pc_from_image.io.depth  # noqa: F401
    import pc_from_image.io.preview  # noqa: F401


@dataclass
class Summary:
    ok: int
    failed: int
    skipped: int
    seconds: float

    @property
    def images_per_second(self) -> float:
        return self.ok / self.seconds if self.seconds > 0 else 0.0


def summarise(outcomes: list[Outcome], started: float) -> Summary:
    count = {s: sum(o.status == s for o in outcomes) for s in STATUSES}
    return Summary(count["ok"], count["failed"], count["skipped"], time.perf_counter() - started)
