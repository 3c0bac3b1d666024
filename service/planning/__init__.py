"""The planning layer: plan options and typed results, the learned and the classical planner.

Layers: `service.core` <- `service.solvers` / `service.inference` <- `service.planning` <-
`service.api` / `service.formats` / `service.cli`. Planning never imports the API; time
comes in as a `service.timing.Budget`.
"""

from service.planning.checked import CheckedPlan, plan_checked
from service.planning.classical import ClassicalPlanner
from service.planning.frame import GeoFrame
from service.planning.options import DECODINGS, PlanOptions
from service.planning.planner import Planner
from service.planning.result import CLASSICAL_MODEL, DecodingReport, ModelInfo, PlanResult, Stage

__all__ = [
    "CLASSICAL_MODEL",
    "DECODINGS",
    "CheckedPlan",
    "ClassicalPlanner",
    "DecodingReport",
    "GeoFrame",
    "ModelInfo",
    "PlanOptions",
    "PlanResult",
    "Planner",
    "Stage",
    "plan_checked",
]
