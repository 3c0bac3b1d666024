"""The planning contract: a `Planner` plans an instance within a budget and returns a `PlanResult`."""

from __future__ import annotations

from typing import Protocol

from service.core.instance import Instance
from service.planning.options import PlanOptions
from service.planning.result import ModelInfo, PlanResult
from service.timing import Budget


class Planner(Protocol):
    """The learned planner (`service.planning.learned`) and the classical one (`.classical`)."""

    @property
    def model(self) -> ModelInfo: ...

    def warm_up(self) -> None: ...

    def plan(self, instance: Instance, options: PlanOptions, budget: Budget) -> PlanResult:
        """A feasible route ordered for mission time, found within `budget`."""
        ...
