"""A plan's typed result: the route, what produced it (`DecodingReport`) and which model (`ModelInfo`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

from service import __version__


@dataclass(frozen=True)
class ModelInfo:
    name: str
    version: str
    sha256: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


CLASSICAL_MODEL = ModelInfo("classical-clarke-wright", __version__)


@dataclass(frozen=True)
class Stage:
    """One step of a plan: what ran, for how long (ms), and the mission time (s) it reached."""

    name: str
    ms: float
    mission_time_s: float

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "ms": round(self.ms, 3), "mission_time_s": self.mission_time_s}


@dataclass(frozen=True)
class DecodingReport:
    """How the route was found: the response's `decoding` object.

    `strategy` names what produced the route ("+refine" when refined); `fallback` is true
    only when the learned model could not be used, and `fallback_reason` says why;
    `reason` explains a choice that is not the obvious answer (the classical start chosen
    by auto, greedy's route answering a strategy the budget could not fit).
    """

    strategy: str
    compute_ms: float
    budget_ms: float | None
    width: int | None = None
    refined: bool = False
    fallback: bool = False
    fallback_reason: str | None = None
    requested: str | None = None
    truncated: bool = False
    stages: tuple[Stage, ...] = ()
    sectors: int | None = None
    reason: str | None = None  # why this route was chosen when it is not the obvious answer

    def with_budget(self, budget_ms: float | None) -> DecodingReport:
        return replace(self, budget_ms=budget_ms)

    def to_dict(self) -> dict[str, Any]:
        body: dict[str, Any] = {
            "strategy": self.strategy,
            "width": self.width,
            "compute_ms": self.compute_ms,
            "budget_ms": self.budget_ms,
            "refined": self.refined,
            "fallback": self.fallback,
            "fallback_reason": self.fallback_reason,
        }
        if self.requested is not None:
            body["requested"] = self.requested
            body["truncated"] = self.truncated
            body["stages"] = [stage.to_dict() for stage in self.stages]
        if self.sectors is not None:
            body["sectors"] = self.sectors
        if self.reason is not None:
            body["reason"] = self.reason
        return body


@dataclass(frozen=True)
class PlanResult:
    """A feasible route ordered for mission time, with its report and model."""

    route: list[int]
    decoding: DecodingReport
    model: ModelInfo = field(default=CLASSICAL_MODEL)
