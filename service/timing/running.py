"""The running ratios that make measured predictions follow the machine (the cost model's pace
and speed, PyVRP's uncut pace): each observation moves the ratio a `weight` of the way towards
it in logarithms, both held within their bounds."""

from __future__ import annotations

import math


def toward_in_logs(current: float, observed: float, weight: float, low: float, high: float) -> float:
    """`current` moved `weight` of the way to `observed` (first held within [low, high]) in
    logarithms, the result within [low, high]."""
    observed = min(max(observed, low), high)
    moved = math.exp((1.0 - weight) * math.log(current) + weight * math.log(observed))
    return min(max(moved, low), high)
