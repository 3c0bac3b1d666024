"""Classical solvers, all returning a feasible route in the API's index convention."""

from __future__ import annotations

from collections.abc import Callable

from service.core.instance import Instance

SOLVER_NAMES = ("cw", "ortools", "pyvrp")


def get_solver(name: str) -> Callable[..., list[int]]:
    """The solver `name`: solve(instance, time_limit_ms=..., seed=...) -> route."""
    if name == "cw":
        from service.solvers.clarke_wright import solve_clarke_wright

        return lambda instance, time_limit_ms=None, seed=0: solve_clarke_wright(instance)
    if name == "ortools":
        from service.solvers.ortools_adapter import solve_ortools

        return solve_ortools
    if name == "pyvrp":
        from service.solvers.pyvrp_adapter import solve_pyvrp

        return solve_pyvrp
    raise ValueError(f"unknown solver {name!r}; choose one of {', '.join(SOLVER_NAMES)}")


def solve(instance: Instance, name: str, time_limit_ms: float | None = None, seed: int = 0) -> list[int]:
    return get_solver(name)(instance, time_limit_ms=time_limit_ms, seed=seed)
