"""Time as planning hands it down: the `Budget` object and the measured `TimingModel`."""

from service.timing.budget import Budget
from service.timing.model import TIMING, LinearMs, TimingModel, load_timing_model

__all__ = ["TIMING", "Budget", "LinearMs", "TimingModel", "load_timing_model"]
