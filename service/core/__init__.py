"""Pure-numpy problem core shared by the trainer and the server (PROBLEM.md)."""

from service.core.charging import ChargerParams
from service.core.evaluate import InfeasibleRouteError, RouteEvaluation, evaluate_route, route_problems
from service.core.instance import FEASIBILITY_RTOL, Instance, InstanceError
from service.core.physics import ParameterError, RotorParams
from service.core.uav import UavParams

__all__ = [
    "FEASIBILITY_RTOL",
    "ChargerParams",
    "InfeasibleRouteError",
    "Instance",
    "InstanceError",
    "ParameterError",
    "RotorParams",
    "RouteEvaluation",
    "UavParams",
    "evaluate_route",
    "route_problems",
]
