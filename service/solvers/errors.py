"""Errors raised by the classical solvers."""

from __future__ import annotations


class SolverTimeout(RuntimeError):
    """The solver found no feasible route within its time limit (benchmarks count it as unsolved)."""

    def __init__(self, solver: str, time_limit_ms: float, n_points: int):
        super().__init__(
            f"{solver} found no feasible route for {n_points} task points within {time_limit_ms:.0f} ms"
        )
        self.solver = solver
        self.time_limit_ms = time_limit_ms
        self.n_points = n_points
