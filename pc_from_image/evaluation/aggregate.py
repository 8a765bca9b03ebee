"""Per-category and overall means of per-view numbers (raw units; no table scaling here).

Two overall means, both kept: ``category_mean`` is the mean of the per-category means (every
category weighs the same: the paper's "mean" column, Tables 1-3, the headline number) and
``sample_mean`` is the mean over all views (categories weigh by their view counts). A value of
None (a metric a model does not produce, e.g. depth for PSGN, or no measurable pixel) is left out
of every mean; a mean over nothing is None.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any


def mean_or_none(values: Iterable[float | None]) -> float | None:
    """Arithmetic mean of the values that are not None (NaN counts as None); None if there are none."""
    kept = [float(v) for v in values if v is not None and not math.isnan(float(v))]
    return math.fsum(kept) / len(kept) if kept else None


def aggregate(records: Sequence[dict[str, Any]], keys: Sequence[str], category_order: Sequence[str]) -> dict[str, Any]:
    """records: one dict per view with "category" and the metric keys -> summary dict:

        categories    the categories present, in category_order
        counts        {category: views}
        per_category  {key: {category: mean or None}}
        category_mean {key: mean of the per-category means that are not None}
        sample_mean   {key: mean over all views}
    """
    present = {r["category"] for r in records}
    unknown = sorted(present - set(category_order))
    if unknown:
        raise ValueError(f"records have categories {unknown} that are not in the category order {list(category_order)}")
    cats = [c for c in category_order if c in present]
    by_cat = {c: [r for r in records if r["category"] == c] for c in cats}
    per_category = {k: {c: mean_or_none(r.get(k) for r in by_cat[c]) for c in cats} for k in keys}
    return {
        "categories": cats,
        "counts": {c: len(by_cat[c]) for c in cats},
        "per_category": per_category,
        "category_mean": {k: mean_or_none(per_category[k].values()) for k in keys},
        "sample_mean": {k: mean_or_none(r.get(k) for r in records) for k in keys},
    }
