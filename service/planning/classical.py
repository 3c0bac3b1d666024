"""The classical planner: Clarke-Wright savings (or the sweep, `sweep.classical_start`), refined
to the deadline (our search, then PyVRP).

The one classical path: the learned planner answers with it outside the policy's range
(a fallback), the API serves it when no model could be loaded (degraded mode) and when
the learned planner fails, and benchmarks run it as "CW + refine".
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from service.core.instance import Instance
from service.planning.incumbent import plan_against_incumbent
from service.planning.options import PlanOptions
from service.planning.outcome import Outcome, stage
from service.planning.result import CLASSICAL_MODEL, ModelInfo, PlanResult, Stage
from service.planning.start import plan_from_start
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.refine import refine, warm_up_uncut_steps
from service.solvers.sweep import CLARKE_WRIGHT, classical_start
from service.timing import TIMING, Budget


class ClassicalPlanner:
    """Clarke-Wright + refinement; `reason` is the fallback reason its answers carry (None: not a fallback)."""

    def __init__(
        self,
        reason: str | None = "no learned model loaded",
        refine_method: str = "auto",
        observe_clarke_wright: Callable[[int, float], None] | None = None,
    ):
        """`observe_clarke_wright(n_points, cpu_ms)` is told how long each Clarke-Wright run took
        the planning thread (the learned planner's cost model)."""
        self.reason = reason
        self.refine_method = refine_method
        self.observe_clarke_wright = observe_clarke_wright

    @property
    def model(self) -> ModelInfo:
        return CLASSICAL_MODEL

    def warm_up(self) -> None:
        """Clarke-Wright's first call, and PyVRP's uncut steps at n = 300 (their first-call costs)
        and then at n = 1000 (~100 ms idle: a first measure of this machine's pace for them; at
        n = 300 their predictions' margin hid a load that doubled them at n = 1000)."""
        instance = Instance.build([0.0, 0.0], [[100.0, 0.0], [0.0, 100.0], [-100.0, 50.0]])
        clarke_wright_trips(instance)
        rng = np.random.default_rng(1000)
        for n_points in (300, 1000):
            warm_up_uncut_steps(Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (n_points, 2))))

    def start(self, instance: Instance, available_ms: float) -> tuple[str, list[list[int]], Stage]:
        """The classical start (`sweep.classical_start`: Clarke-Wright, or the sweep on large
        short-trip missions with a short budget) as a plan's stage: (its name, its trips, the
        stage). A Clarke-Wright run's planning-thread CPU time is told to `observe_clarke_wright`."""
        t0, cpu_0 = time.perf_counter(), time.thread_time()
        name, trips = classical_start(instance, available_ms)
        if name == CLARKE_WRIGHT and self.observe_clarke_wright is not None:
            self.observe_clarke_wright(instance.n_points, (time.thread_time() - cpu_0) * 1000.0)
        return name, trips, stage(name, t0, instance, trips)

    def outcome(
        self,
        instance: Instance,
        budget: Budget,
        refine_trips: bool,
        reason: str | None,
        fallback: bool = True,
    ) -> Outcome:
        """The classical start's trips (`start`), refined to `budget` when `refine_trips`, as a
        plan's outcome: a fallback with `reason` (the model could not be used), or with
        `fallback` false a choice whose `reason` says why."""
        name, trips, started = self.start(instance, budget.left_ms())
        if fallback:
            found = Outcome(trips, name, fallback=reason is not None, fallback_reason=reason)
        else:
            found = Outcome(trips, name, reason=reason)
        found.stages.append(started)
        if not refine_trips:
            return found
        patience_s = TIMING.refine_patience_s(instance.n_points)
        return found.refine(instance, refine, budget, self.refine_method, patience_s)

    def plan(
        self, instance: Instance, options: PlanOptions, budget: Budget, reason: str | None = None
    ) -> PlanResult:
        if options.incumbent is not None:
            fresh = replace(options, incumbent=None)
            return plan_against_incumbent(
                lambda left: self.plan(instance, fresh, left, reason), instance, budget, options.incumbent
            )
        if instance.start is not None:
            return plan_from_start(
                lambda base, left: self.plan(base, replace(options, incumbent=None), left, reason),
                instance,
                budget,
                options.decoding,
            )
        started = time.perf_counter()
        inner = budget.less_ms(TIMING.plan_reserve_ms(instance.n_points, budget.total_ms))
        outcome = self.outcome(instance, inner, options.refine is not False, reason or self.reason)
        return outcome.result(instance, started, budget, options.decoding, self.model, self._rescue(instance))

    def _rescue(self, instance: Instance):
        return lambda reason: self.outcome(instance, Budget.unlimited(), False, reason)
