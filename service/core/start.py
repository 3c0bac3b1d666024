"""Where the UAV is when it asks for a plan (PROBLEM.md section 6): position, charge, committed points."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# route index of the start position (PROBLEM.md section 6)
START_NODE = -1


@dataclass(frozen=True, eq=False)
class StartState:
    """The UAV's position now (metres, the instance's frame), its state of charge in (0, 1], and the
    task points (1-based indices) it has committed to fly next, in order."""

    position_m: np.ndarray
    soc: float
    committed: tuple[int, ...] = ()

    @classmethod
    def at(cls, x_m: float, y_m: float, soc: float, committed=()) -> StartState:
        return cls(np.array([float(x_m), float(y_m)]), float(soc), tuple(int(c) for c in committed))

    @property
    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.position_m))) and math.isfinite(self.soc)
