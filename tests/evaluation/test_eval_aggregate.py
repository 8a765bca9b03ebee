"""Per-category means, the mean of category means (headline) and the mean over views, by hand."""

import math

import pytest

from pc_from_image.evaluation.aggregate import aggregate, mean_or_none


def _rec(cat, cd, depth):
    return {"category": cat, "cd": cd, "depth": depth}


def test_means_by_hand():
    records = [_rec("b", 1.0, None), _rec("a", 10.0, 2.0), _rec("b", 3.0, None), _rec("b", 5.0, None), _rec("a", 20.0, float("nan"))]
    s = aggregate(records, ["cd", "depth"], ["a", "b", "c"])
    assert s["categories"] == ["a", "b"]  # data set order, absent "c" dropped
    assert s["counts"] == {"a": 2, "b": 3}
    assert s["per_category"]["cd"] == {"a": 15.0, "b": 3.0}
    assert s["category_mean"]["cd"] == 9.0  # (15 + 3) / 2: every category weighs the same
    assert s["sample_mean"]["cd"] == pytest.approx(39.0 / 5)  # every view weighs the same
    # None and NaN are "not measured": left out; a category with nothing measured is None.
    assert s["per_category"]["depth"] == {"a": 2.0, "b": None}
    assert s["category_mean"]["depth"] == 2.0 and s["sample_mean"]["depth"] == 2.0


def test_nothing_measured_gives_none():
    s = aggregate([_rec("a", 1.0, None)], ["depth"], ["a"])
    assert s["per_category"]["depth"] == {"a": None}
    assert s["category_mean"]["depth"] is None and s["sample_mean"]["depth"] is None
    assert mean_or_none([]) is None and mean_or_none([None, math.nan]) is None


def test_unknown_category_is_an_error():
    with pytest.raises(ValueError, match=r"categories \['z'\]"):
        aggregate([_rec("z", 1.0, 1.0)], ["cd"], ["a", "b"])
