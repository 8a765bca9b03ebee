"""INPUT... of `pcfi reconstruct` -> one Job per photo: where its mask comes from, its output stem.

Photos: a file is taken as given (whatever its suffix); a folder is searched recursively for
files with an image suffix (io.photo_files.IMAGE_EXTENSIONS), skipping mask files (inside a
`masks` folder, or named `*_mask.png`) and anything under the output folder.

Mask of a photo x.<ext> (the first that exists wins):
    1. --mask FILE (only with a single photo)
    2. --masks DIR: DIR/<rel dir>/x.png, DIR/<rel dir>/x_mask.png, DIR/x.png, DIR/x_mask.png
    3. beside the photo: masks/x.png, x_mask.png (io.photo_files.mask_file_for)
    4. the photo's alpha channel; with --mask auto, GrabCut when there is no alpha channel.

Output stems come from the photo's path relative to its root (the folder given, or the photo's
own folder for a file), through outputs.safe_stem. Photos whose stems collide (x.jpg and x.png,
or two x.jpg given from different folders) get the suffix appended ("x_jpg"), then "-2", "-3".
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from pc_from_image.inference.outputs import safe_part, safe_stem
from pc_from_image.io.photo_files import IMAGE_EXTENSIONS, find_photos, mask_file_for
from pc_from_image.preprocess.prepare import AUTO


@dataclass
class Job:
    """One photo to reconstruct. mask: a mask file, AUTO, or None (alpha channel); error: why it
    cannot even be attempted (e.g. a missing input), else None."""

    image: Path
    root: Path
    rel: PurePosixPath
    mask: Path | str | None = None
    stem: PurePosixPath = PurePosixPath("_")
    error: str | None = None


def _under(path: Path, folder: Path | None) -> bool:
    if folder is None:
        return False
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except ValueError:
        return False


def find_mask(image: Path, rel: PurePosixPath, masks_dir: Path | None) -> Path | None:
    """Rules 2 and 3 of the module docstring; None if no mask file exists."""
    stem = image.stem
    if masks_dir is not None:
        sub = Path(masks_dir) / Path(*rel.parent.parts) if rel.parent.parts else Path(masks_dir)
        for c in (sub / f"{stem}.png", sub / f"{stem}_mask.png", Path(masks_dir) / f"{stem}.png", Path(masks_dir) / f"{stem}_mask.png"):
            if c.is_file() and c.resolve() != image.resolve():
                return c
    return mask_file_for(image)


def collect_jobs(
    inputs: list[Path],
    mask: Path | str | None = None,
    masks_dir: Path | None = None,
    out_dir: Path | None = None,
) -> list[Job]:
    """Jobs for the given files / folders, in input order (folders sorted), duplicates dropped.

    mask: a mask file (applies to the single photo), AUTO, or None. Raises ValueError when a mask
    file is given for several photos.
    """
    jobs: list[Job] = []
    seen: set[Path] = set()
    for given in inputs:
        given = Path(given)
        if given.is_dir():
            photos = [p for p in find_photos(given, recursive=True) if not _under(p, out_dir)]
            if not photos:
                jobs.append(Job(given, given, PurePosixPath(given.name or "_"), error=f"{given}: no images found (suffixes {', '.join(IMAGE_EXTENSIONS)}); give image files or a folder holding them"))
            for p in photos:
                if p.resolve() not in seen:
                    seen.add(p.resolve())
                    jobs.append(Job(p, given, PurePosixPath(p.relative_to(given).as_posix())))
        elif given.exists():
            if given.resolve() not in seen:
                seen.add(given.resolve())
                jobs.append(Job(given, given.parent, PurePosixPath(given.name)))
        else:
            jobs.append(Job(given, given.parent, PurePosixPath(given.name or "_"), error=f"{given}: no such file or folder; check the path"))
    photos = [j for j in jobs if j.error is None]
    explicit = mask is not None and str(mask) != AUTO
    if explicit and len(photos) > 1:
        raise ValueError(f"--mask FILE applies to one photo, but {len(photos)} were given; use --masks DIR for several")
    for job in photos:
        if explicit:
            job.mask = Path(mask)
        else:
            found = find_mask(job.image, job.rel, masks_dir)
            job.mask = found if found is not None else (AUTO if mask is not None else None)
    assign_stems(jobs)
    return jobs


def assign_stems(jobs: list[Job]) -> None:
    """Give every job a distinct output stem (module docstring); case-insensitive file systems count."""
    base = [safe_stem(j.rel) for j in jobs]
    counts: dict[str, int] = {}
    for b in base:
        counts[str(b).lower()] = counts.get(str(b).lower(), 0) + 1
    taken: set[str] = set()
    for job, b in zip(jobs, base):
        stem = b
        if counts[str(b).lower()] > 1 and job.image.suffix:
            stem = b.with_name(f"{b.name}_{safe_part(job.image.suffix[1:], keep_dots=False)}")
        candidate, n = stem, 1
        while str(candidate).lower() in taken:
            n += 1
            candidate = stem.with_name(f"{stem.name}-{n}")
        taken.add(str(candidate).lower())
        job.stem = candidate
