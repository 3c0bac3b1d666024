"""How long PyVRP's steps that cannot be cut short take on this machine: its set-up (data,
neighbours, operators) and one exhaustive pass of its local search.

The timing model predicts both, with margin, on the machine they were measured on: the set-up
per point (`TIMING.pyvrp_setup_s`), the pass per point and trip of its start, by
neighbourhood size (`pyvrp_pass_first`). `UNCUT_PACE` follows this process's machine:
every such step predicted at `min_predicted_ms` or more is timed, and the running ratio of
wall time over prediction (a mean in logarithms, within the timing model's `pyvrp_uncut_pace`
bounds; never below 1) multiplies the predictions that decide whether these steps fit a
budget. A pace high enough to keep PyVRP out would not be observed again, so without
observations it decays towards the lowest pace it has observed (1 before any: the machine
has not been seen faster), its distance to that floor in logarithms halving every
`half_life_s`. One per process: the steps' speed is the machine's, whichever planner runs
them.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field

from service.timing import TIMING
from service.timing.running import toward_in_logs


@dataclass
class UncutPace:
    """Wall time over predicted time of PyVRP's uncut steps, followed step by step."""

    observed_pace: float = 1.0  # as of the last observation
    lowest_pace: float = math.inf  # the lowest pace observed (the floor it decays to; 1 before any)
    observed_at: float = field(default_factory=time.monotonic)
    observations: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    @property
    def pace(self) -> float:
        """The pace now: the last observed one, decayed towards the lowest observed since then."""
        elapsed_s = max(time.monotonic() - self.observed_at, 0.0)
        floor = self.lowest_pace if self.observations else 1.0
        above = math.log(self.observed_pace / floor)
        return floor * math.exp(above * 0.5 ** (elapsed_s / TIMING.pyvrp_uncut_pace.half_life_s))

    def reset(self) -> None:
        """Back to the timing model's predictions, as at start-up (tests)."""
        with self._lock:
            self.observed_pace, self.observed_at, self.observations = 1.0, time.monotonic(), 0
            self.lowest_pace = math.inf

    def observe(self, wall_s: float, predicted_s: float) -> None:
        """Move the pace towards one step's wall time over its prediction (unscaled)."""
        settings = TIMING.pyvrp_uncut_pace
        if not (predicted_s * 1000.0 >= settings.min_predicted_ms and wall_s > 0.0):
            return
        with self._lock:
            self.observed_pace = toward_in_logs(
                self.pace, wall_s / predicted_s, settings.weight, settings.min, settings.max
            )
            self.lowest_pace = min(self.lowest_pace, self.observed_pace)
            self.observed_at = time.monotonic()
            self.observations += 1


UNCUT_PACE = UncutPace()


def setup_predicted_s(n_points: int) -> float:
    """PyVRP's set-up time on the timing model's machine (`TIMING.pyvrp_setup_s`)."""
    return TIMING.pyvrp_setup_s(n_points)


def pass_predicted_s(n_points: int, n_trips: int, num_neighbours: int) -> float:
    """One exhaustive pass of PyVRP's local search over `num_neighbours` granular neighbours
    from a start of `n_trips` trips on the timing model's machine
    (`TIMING.pyvrp_pass_first_per_point_trip_ms[num_neighbours]` x points x trips); a
    neighbourhood size the timing model has not measured is a ValueError."""
    per_point_trip_ms = TIMING.pyvrp_pass_first_per_point_trip_ms.get(num_neighbours)
    if per_point_trip_ms is None:
        measured = ", ".join(str(k) for k in sorted(TIMING.pyvrp_pass_first_per_point_trip_ms))
        raise ValueError(f"no pass time measured for {num_neighbours} neighbours (measured: {measured})")
    return per_point_trip_ms * n_points * max(1, n_trips) / 1000.0
