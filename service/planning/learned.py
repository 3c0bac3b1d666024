"""The learned planner: the policy's decoding within a latency budget, refined, never infeasible.

`LearnedPlanner.plan` returns a feasible route ordered for mission time:

- `decoding="auto"` (`service.planning.auto`): greedy, Clarke-Wright as a second start,
  the largest policy search the calibrated cost model says fits, then refinement to the
  deadline; or Clarke-Wright + refinement when the policy cannot pay for itself.
- An explicit strategy runs alone (refined only when `refine` is true), bounded by the
  budget (anytime: the best found so far, `truncated` when cut short).
- Outside the trained range (n below it, R/s outside it) the classical planner answers
  (`fallback: true` with the reason); n above it is split into angular sectors decoded
  in one batched pass (`RoutingBatch.sectors`) and refined across borders.

`warm_up` runs a few requests and measures this process's costs (`service.planning.costs`).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from service.core.features import normalised_trip_range
from service.core.instance import Instance
from service.inference.decoding import (
    BeamSearch,
    DecodeContext,
    DecodingError,
    Greedy,
    Multistart,
    Sampling,
    strategy_for,
)
from service.inference.onnx_policy import OnnxPolicy
from service.inference.problems import RoutingBatch
from service.planning.auto import decode_stage, plan_auto, predicted_ms, run_choice
from service.planning.classical import ClassicalPlanner
from service.planning.costs import CostModel, calibrate
from service.planning.incumbent import plan_against_incumbent
from service.planning.options import PlanOptions
from service.planning.outcome import Outcome, decoded_label, decoded_outcome
from service.planning.result import ModelInfo, PlanResult
from service.planning.start import plan_from_start
from service.planning.value_table import ValueTable
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.refine import refine
from service.timing import TIMING, Budget

log = logging.getLogger("uav_route.planning")


@dataclass(frozen=True)
class PlannerSettings:
    """How `auto` spends a budget (timing constants are the timing model's); validated on creation."""

    search_share: float = 0.5  # of the time left after greedy, when refinement follows
    max_samples: int = 1280
    min_samples: int = 16
    sector_points: int = 150  # decomposition above the trained size
    refine_method: str = "auto"
    classical_candidate: bool = True  # auto also scores Clarke-Wright and refines the better start
    search_if_within: float = 0.10  # search only when greedy is within this of Clarke-Wright
    max_greedy_share: float = 0.5  # with refinement, greedy must fit this share of the budget
    # auto skips a model whose manifest says its gap to Clarke-Wright on instances like the
    # request is above this (%): its start would only cost refinement time (None: always try it)
    policy_gap_limit_pct: float | None = 0.0
    # auto chooses by the manifest's decoding-value table when it has one for these files
    use_value_table: bool = True

    def __post_init__(self):
        if not 0.0 < self.search_share <= 1.0:
            raise ValueError(f"search_share must be in (0, 1], got {self.search_share}")
        if self.sector_points < 10:
            raise ValueError(f"sector_points must be >= 10, got {self.sector_points}")


class LearnedPlanner:
    """The planner behind POST /route and `uav-route solve --solver model`."""

    def __init__(self, policy: OnnxPolicy, settings: PlannerSettings | None = None):
        self.policy = policy
        self.settings = settings or PlannerSettings()
        self.costs = CostModel()
        self.warmed_up = False
        self.classical = ClassicalPlanner(
            reason=None,
            refine_method=self.settings.refine_method,
            observe_clarke_wright=lambda n_points, cpu_ms: self.costs.observe_clarke_wright(n_points, cpu_ms),
        )
        table = ValueTable.from_manifest(policy.manifest) if self.settings.use_value_table else None
        self.value_table: ValueTable | None = table

    @classmethod
    def load(
        cls, model_dir: str | Path, threads: int = 1, settings: PlannerSettings | None = None
    ) -> LearnedPlanner:
        """Verify and load the model; raises ModelLoadError."""
        return cls(OnnxPolicy.load(model_dir, threads=threads), settings)

    @property
    def model(self) -> ModelInfo:
        info = self.policy.info
        return ModelInfo(str(info["name"]), str(info["version"]), info.get("sha256"))

    @property
    def trained_on(self) -> dict[str, float]:
        return self.policy.trained_on

    def warm_up(self) -> CostModel:
        """Run a few requests (every strategy, refine, the fallback), then fit the cost model (~1-2 s)."""
        rng = np.random.default_rng(12345)
        for n in (12, 60):
            instance = Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (n, 2)))
            context = DecodeContext(self.policy, RoutingBatch.whole(instance))
            for strategy in (Greedy(), Sampling(8, seed=0), BeamSearch(4), Multistart(False)):
                strategy.decode(context)
            trips = clarke_wright_trips(instance)
            for method in ("numpy", "pyvrp"):  # imports and first-call costs happen here
                refine(instance, trips, time.perf_counter() + 0.02, method=method)
        self.classical.warm_up()
        self.costs = calibrate(self.policy, rng)
        log.info("cost model fitted: %s", self.costs.summary())
        instance = Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (30, 2)))
        self.plan(instance, PlanOptions(), Budget.start(30.0))
        self.warmed_up = True
        return self.costs

    def out_of_range_reason(self, instance: Instance) -> str | None:
        """Why the policy must not route this instance (None: it may, possibly by sectors)."""
        trained = self.trained_on
        n = instance.n_points
        if n < trained["n_min"]:
            return (
                f"n = {n} task points is below the policy's trained range "
                f"[{trained['n_min']:g}, {trained['n_max']:g}]"
            )
        r_norm = normalised_trip_range(instance)
        if not trained["range_norm_min"] <= r_norm <= trained["range_norm_max"]:
            return (
                f"range / map scale R/s = {r_norm:.3g} is outside the policy's trained range "
                f"[{trained['range_norm_min']:g}, {trained['range_norm_max']:g}]"
            )
        return None

    def batch_for(self, instance: Instance) -> RoutingBatch:
        trained = self.trained_on
        if instance.n_points <= trained["n_max"]:
            return RoutingBatch.whole(instance)
        size = min(self.settings.sector_points, int(trained["n_max"]))
        return RoutingBatch.sectors(instance, size, range_norm_max=trained["range_norm_max"])

    def plan(self, instance: Instance, options: PlanOptions, budget: Budget) -> PlanResult:
        """A feasible ordered route within `budget` (see the module docstring); never worse than
        `options.incumbent`, repaired."""
        if options.incumbent is not None:
            fresh = replace(options, incumbent=None)
            return plan_against_incumbent(
                lambda left: self.plan(instance, fresh, left), instance, budget, options.incumbent
            )
        if instance.start is not None:
            return plan_from_start(
                lambda base, left: self.plan(base, replace(options, incumbent=None), left),
                instance,
                budget,
                options.decoding,
            )
        started, cpu_started = time.perf_counter(), time.thread_time()
        inner = budget.less_ms(TIMING.plan_reserve_ms(instance.n_points, budget.total_ms))
        refine_classical = options.refine is not False
        reason = self.out_of_range_reason(instance)
        if reason is not None:
            outcome = self.fallback(instance, inner, refine_classical, reason)
        else:
            try:
                if options.decoding == "auto":
                    outcome = plan_auto(self, instance, started, inner, options)
                else:
                    outcome = self._explicit(instance, options, inner)
            except DecodingError as err:
                outcome = self.fallback(instance, inner, refine_classical, str(err))
        self._observe_pace(started, cpu_started)
        rescue = self.classical._rescue(instance)
        return outcome.result(instance, started, budget, options.decoding, self.model, rescue)

    def plan_choice(
        self, instance: Instance, choice: str, budget: Budget, refine: bool = True, seed: int = 0
    ) -> PlanResult:
        """One choice of the decoding-value table (`service.planning.value_table.CHOICES`) run
        as `auto` runs it, through the same deadline and result path (the table's measurements)."""
        started, cpu_started = time.perf_counter(), time.thread_time()
        inner = budget.less_ms(TIMING.plan_reserve_ms(instance.n_points, budget.total_ms))
        outcome = run_choice(self, instance, self.batch_for(instance), choice, inner, refine, seed)
        self._observe_pace(started, cpu_started)
        rescue = self.classical._rescue(instance)
        return outcome.result(instance, started, budget, "auto", self.model, rescue)

    def _observe_pace(self, started: float, cpu_started: float) -> None:
        """Feed the cost model's pace one plan's wall and planning-thread CPU time."""
        wall_ms = (time.perf_counter() - started) * 1000.0
        self.costs.observe(wall_ms, (time.thread_time() - cpu_started) * 1000.0)

    def plan_classical(self, instance: Instance, budget: Budget, refine_trips: bool = True) -> PlanResult:
        """Clarke-Wright (+ refine) through the same deadline and result path (benchmarks, tests)."""
        started = time.perf_counter()
        inner = budget.less_ms(TIMING.plan_reserve_ms(instance.n_points, budget.total_ms))
        outcome = self.fallback(instance, inner, refine_trips, "requested")
        rescue = self.classical._rescue(instance)
        return outcome.result(instance, started, budget, "classical", self.model, rescue)

    def fallback(self, instance: Instance, budget: Budget, refine_trips: bool, reason: str) -> Outcome:
        """The classical planner's outcome, marked as a fallback with `reason`."""
        return self.classical.outcome(instance, budget, refine_trips, reason)

    def classical_choice(
        self, instance: Instance, budget: Budget, refine_trips: bool, reason: str
    ) -> Outcome:
        """The classical planner's outcome, chosen over the model's for `reason` (not a fallback)."""
        return self.classical.outcome(instance, budget, refine_trips, reason, fallback=False)

    def refined(self, instance: Instance, outcome: Outcome, budget: Budget) -> Outcome:
        patience_s = TIMING.refine_patience_s(instance.n_points)
        return outcome.refine(instance, refine, budget, self.settings.refine_method, patience_s)

    def _explicit(self, instance: Instance, options: PlanOptions, budget: Budget) -> Outcome:
        """The requested strategy alone; anytime: when the cost model says it does not fit the
        budget, greedy runs first and the better complete route of the two is the answer."""
        strategy = strategy_for(
            options.decoding,
            samples=options.samples,
            beam_width=options.beam_width,
            augment=options.augment,
            seed=options.seed,
        )
        context = DecodeContext(self.policy, self.batch_for(instance))
        stages: list = []
        greedy_first = None
        needed_ms = predicted_ms(self, context.batch, strategy)
        if not isinstance(strategy, Greedy) and not budget.unbounded and needed_ms > budget.left_ms():
            greedy_first = decode_stage(self, context, Greedy(), budget.deadline, stages)
        decoded = decode_stage(self, context, strategy, budget.deadline, stages)
        outcome = decoded_outcome(decoded, context.batch)
        if greedy_first is not None:
            outcome.reason = (
                f"the budget ({budget.total_ms:g} ms) does not fit {decoded_label(decoded)} (predicted "
                f"{needed_ms:.0f} ms): greedy ran first"
            )
            if greedy_first.mission_time_s < decoded.mission_time_s:
                outcome = decoded_outcome(greedy_first, context.batch)
                outcome.truncated = True
                outcome.reason = (
                    f"the budget ({budget.total_ms:g} ms) does not fit {decoded_label(decoded)} (predicted "
                    f"{needed_ms:.0f} ms): greedy's route, better than the cut-short {strategy.name}"
                )
        outcome.stages = stages
        if options.refine:
            outcome = self.refined(instance, outcome, budget)
        return outcome
