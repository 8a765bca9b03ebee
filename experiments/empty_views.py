"""Views whose mask is (nearly) empty: the renders a thin model can give from some cameras.

    .venv/bin/python experiments/empty_views.py --data data_out/mixf25 --min-pixels 20

Reads every object of the data set (all splits; a mixed set's entries point into its sources) and
lists each view with fewer than --min-pixels mask pixels: id, split, view, pixels. Prints JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])


def small_views(root: Path, min_pixels: int) -> list[tuple[str, str, int, int]]:
    """(object id, split, view, mask pixels) of every view of root with fewer than min_pixels pixels."""
    from pc_from_image.data.format import read_manifest, read_object

    out = []
    for entry in read_manifest(root)["objects"]:
        mask = read_object(root / entry["file"]).mask
        pixels = mask.reshape(mask.shape[0], -1).sum(axis=1)
        out += [(entry["id"], entry["split"], int(v), int(pixels[v])) for v in np.flatnonzero(pixels < min_pixels)]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, type=Path)
    ap.add_argument("--min-pixels", type=int, default=20)
    args = ap.parse_args(argv)
    views = small_views(args.data, args.min_pixels)
    print(json.dumps({"views": len(views), "empty": sum(1 for v in views if v[3] == 0), "list": views}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
