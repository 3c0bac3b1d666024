"""The classical planner: Clarke-Wright savings behind the RoutePlanner interface.

Used when the learned model cannot be loaded (`degraded_ok`) and whenever the learned
planner fails or returns a route the evaluator rejects. Its answers say `fallback: true`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from service import __version__
from service.api.convert import ParsedRequest
from service.api.schemas import RouteRequest
from service.core.instance import Instance
from service.core.trips import ordered_route
from service.solvers.clarke_wright import solve_clarke_wright

STRATEGY = "clarke-wright"


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns: the route plus the `decoding` and `model` parts of the response."""

    route: list[int]
    decoding: dict[str, Any] = field(default_factory=dict)
    model: dict[str, Any] = field(default_factory=dict)


class ClassicalPlanner:
    """Same interface as service.inference.planner.RoutePlanner, no model needed."""

    def __init__(self, reason: str = "no learned model loaded"):
        self.reason = reason

    @classmethod
    def load(cls, model_dir: Path | str | None = None, threads: int = 1) -> ClassicalPlanner:
        return cls()

    @property
    def model_info(self) -> dict[str, Any]:
        return {"name": f"classical-{STRATEGY}", "version": __version__, "sha256": None}

    def warm_up(self) -> None:
        instance = Instance.build([0.0, 0.0], [[100.0, 0.0], [0.0, 100.0], [-100.0, 50.0]])
        solve_clarke_wright(instance)

    def plan(
        self,
        parsed: ParsedRequest,
        request: RouteRequest | None,
        budget_ms: float,
        reason: str | None = None,
    ) -> PlanResult:
        start = time.perf_counter()
        instance = parsed.instance
        route = ordered_route(instance, solve_clarke_wright(instance))
        decoding = {
            "strategy": STRATEGY,
            "width": None,
            "compute_ms": (time.perf_counter() - start) * 1000.0,
            "budget_ms": budget_ms,
            "refined": False,
            "fallback": True,
            "fallback_reason": reason or self.reason,
        }
        return PlanResult(route=route, decoding=decoding, model=self.model_info)
