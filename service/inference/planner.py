"""The latency-budget route planner: the policy's decoding, refinement and the classical fallback.

`RoutePlanner.plan` always returns a feasible route, ordered for mission time:

- `decoding="auto"`: greedy first (one batched pass) and Clarke-Wright (~1 ms per 50
  points) as a second start; when greedy is within `search_if_within` of it, the largest
  policy search the calibrated cost model says fits half of what is left (multistart
  over the 8 symmetric transforms, multistart without them, or sampling); then
  refinement from the best start to the deadline (`service.solvers.local_search.refine`:
  our local search, then PyVRP warm-started with its result; with 0.4 s or more left,
  PyVRP first runs from its own start for half of it; PyVRP stops early after
  max(50 ms, 10 ms per point) without a better route). When the predicted greedy time
  does not fit `max_greedy_share` of the budget (all of it without refinement),
  Clarke-Wright + refine answers instead (`fallback: true`, with the reason); so it does
  when the manifest says the model is behind Clarke-Wright on instances like this one
  (`policy_gap_limit_pct`; `OnnxPolicy.start_gap`: the held-out set whose R/s span holds
  the request's, at the nearest size, else the run's validation), or when the budget fits
  greedy but no multistart search and greedy alone is behind: explicit strategies still
  use the model.
- An explicit strategy runs alone (no local search unless `refine` is true), still
  bounded by the budget (anytime: the best found so far, `truncated` when cut short).
- Outside the trained range (n below it, R/s outside it) Clarke-Wright + refine answers
  with `fallback: true` and the reason; n above it is split into angular sectors that
  are decoded in one batched pass (`RoutingBatch.sectors`) and refined across borders.

`warm_up` runs a few requests and measures this process's costs (encoder time against
nodes, decoder-step time against rollouts x nodes): the `CostModel` that `auto` plans with.
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from service import __version__
from service.api.convert import ParsedRequest
from service.api.schemas import RouteRequest
from service.cancellation import cancelled
from service.core.evaluate import route_problems
from service.core.features import normalised_trip_range
from service.core.instance import Instance
from service.core.trips import order_trips, trips_mission_time_s, trips_to_route
from service.inference.decoding import (
    NO_DEADLINE,
    BeamSearch,
    DecodeContext,
    Decoded,
    DecodingError,
    Greedy,
    Multistart,
    Sampling,
    best_order_mission_time_s,
    strategy_for,
)
from service.inference.onnx_policy import ModelLoadError, OnnxPolicy
from service.inference.problems import RoutingBatch
from service.solvers.clarke_wright import clarke_wright_trips

CLASSICAL_MODEL = {"name": "classical-clarke-wright", "version": __version__, "sha256": None}

__all__ = ["CostModel", "ModelLoadError", "PlanResult", "PlannerSettings", "RoutePlanner"]


@dataclass(frozen=True)
class PlanResult:
    """The route plus the `decoding` and `model` parts of the response."""

    route: list[int]
    decoding: dict[str, Any]
    model: dict[str, Any]


@dataclass
class CostModel:
    """Predicted wall times (ms) on this process, fitted by `RoutePlanner.warm_up`.

    encoder_ms = e0 + e1 * rows * nodes + e2 * rows * nodes^2
    step_ms    = s0 + s1 * rows * nodes          (one decoder call plus the numpy step)
    Defaults are measurements on a busy 2-core machine (conservative until calibrated).
    """

    encoder: tuple[float, float, float] = (0.5, 0.035, 3.0e-5)
    step: tuple[float, float] = (0.15, 8.0e-5)
    beam_factor: float = 1.6  # beam steps also re-index the state (measured; auto picks multistart/sampling)
    steps_per_point: float = 1.25  # greedy rollout length / n for this model (measured)
    clarke_wright: tuple[float, float] = (0.2, 0.03)  # ms = c0 + c1 * n
    calibrated: bool = False

    def cw_ms(self, n_points: int) -> float:
        return self.clarke_wright[0] + self.clarke_wright[1] * n_points

    def encoder_ms(self, rows: int, nodes: int) -> float:
        e0, e1, e2 = self.encoder
        return e0 + e1 * rows * nodes + e2 * rows * nodes * nodes

    def step_ms(self, rows: int, nodes: int) -> float:
        s0, s1 = self.step
        return s0 + s1 * rows * nodes

    def greedy_ms(self, groups: int, nodes: int) -> float:
        steps = self.steps_per_point * (nodes - 1) + 2
        return self.encoder_ms(groups, nodes) + steps * self.step_ms(groups, nodes)


@dataclass(frozen=True)
class PlannerSettings:
    """How `auto` spends a budget; validated on creation."""

    safety: float = 1.3  # predictions are multiplied by this before they are trusted
    # how long a plan runs past its deadline (the search's last step, ordering, checking,
    # the result): set on a 2 GHz Xeon core, where it ran up to
    # 1.7 / 2.4 / 3.2 ms late at n = 20 / 100 / 200 (1 ms + 0.004 ms per point until session
    # 15, enough on the AMD EPYC of the 2026-12-13 full run, kept only 8 % of 10 ms runs
    # at n = 100 on the Xeon)
    reserve_ms: float = 1.5
    reserve_ms_per_point: float = 0.008
    reserve_share: float = 0.03  # of the budget: scheduling jitter and the last iteration's overrun
    search_share: float = 0.5  # of the time left after greedy, when refinement follows
    max_samples: int = 1280
    min_samples: int = 16
    sector_points: int = 150  # decomposition above the trained size
    refine_method: str = "auto"
    # refinement runs to the deadline, but PyVRP stops after max(this, per point x n) without
    # a better route: small instances converge in a few ms and need not wait for the deadline,
    # while from n ~ 100 on PyVRP still finds better routes after long plateaus
    refine_patience_min_ms: float = 50.0
    refine_patience_ms_per_point: float = 10.0
    classical_candidate: bool = True  # auto also scores Clarke-Wright and refines the better start
    search_if_within: float = 0.10  # search only when greedy is within this of Clarke-Wright
    max_greedy_share: float = 0.5  # with refinement, greedy must fit this share of the budget
    # auto skips a model whose manifest says its gap to Clarke-Wright on instances like the
    # request is above this (%): its start would only cost refinement time (None: always try it)
    policy_gap_limit_pct: float | None = 0.0

    def __post_init__(self):
        if self.safety < 1.0:
            raise ValueError(f"safety must be >= 1, got {self.safety}")
        if not 0.0 < self.search_share <= 1.0:
            raise ValueError(f"search_share must be in (0, 1], got {self.search_share}")
        if self.sector_points < 10:
            raise ValueError(f"sector_points must be >= 10, got {self.sector_points}")


def _refine_function():
    """The solvers' `refine(instance, trips, deadline, method)`, or None where it is missing."""
    try:
        from service.solvers.local_search import refine
    except ImportError:  # pragma: no cover - the solvers package ships it
        return None
    return refine


@dataclass
class _Outcome:
    trips: list[list[int]]
    strategy: str
    width: int | None
    truncated: bool = False
    refined: bool = False
    fallback: bool = False
    fallback_reason: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    stages: list[dict[str, Any]] = field(default_factory=list)


def _stage(name: str, t0: float, instance: Instance, trips, mission_s: float | None = None) -> dict[str, Any]:
    """One step of a plan, for the response: what ran, how long, and the mission time it reached."""
    ms = (time.perf_counter() - t0) * 1000.0
    if mission_s is None:
        mission_s = best_order_mission_time_s(instance, trips_to_route(trips))
    return {"name": name, "ms": round(ms, 3), "mission_time_s": mission_s}


def _left_ms(deadline: float) -> float:
    return (deadline - time.perf_counter()) * 1000.0


def _label(decoded: Decoded) -> str:
    return f"{decoded.strategy}:{decoded.width}" + (":truncated" if decoded.truncated else "")


class RoutePlanner:
    """The learned planner behind POST /route and `uav-route solve --solver model`."""

    def __init__(self, policy: OnnxPolicy, settings: PlannerSettings | None = None):
        self.policy = policy
        self.settings = settings or PlannerSettings()
        self.costs = CostModel()
        self.warmed_up = False
        self._refine = _refine_function()

    @classmethod
    def load(
        cls, model_dir: str | Path, threads: int = 1, settings: PlannerSettings | None = None
    ) -> RoutePlanner:
        """Verify and load the model; raises ModelLoadError."""
        return cls(OnnxPolicy.load(model_dir, threads=threads), settings)

    @property
    def model_info(self) -> dict[str, Any]:
        return self.policy.info

    @property
    def trained_on(self) -> dict[str, float]:
        return self.policy.trained_on

    # ------------------------------------------------------------------ warm-up / calibration

    def warm_up(self) -> CostModel:
        """Run a few requests (every strategy, refine, the fallback), then fit the cost model (~1-2 s)."""
        rng = np.random.default_rng(12345)
        for n in (12, 60):
            instance = Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (n, 2)))
            context = DecodeContext(self.policy, RoutingBatch.whole(instance))
            for strategy in (Greedy(), Sampling(8, seed=0), BeamSearch(4), Multistart(False)):
                strategy.decode(context)
            if self._refine is not None:
                trips = clarke_wright_trips(instance)
                for method in ("numpy", "pyvrp"):  # imports and first-call costs happen here
                    self._refine(instance, trips, time.perf_counter() + 0.02, method=method)
        self.costs = calibrate(self.policy, rng)
        instance = Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (30, 2)))
        parsed = ParsedRequest(instance, [None] * instance.n_points, False, None)
        self.plan(parsed, None, 30.0)
        # what is loaded now lives as long as the process: out of the collector's reach, a
        # full collection no longer walks it (measured: a 15-22 ms pause inside a 10 ms request)
        gc.collect()
        gc.freeze()
        self.warmed_up = True
        return self.costs

    # ------------------------------------------------------------------ planning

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

    def _deadline(self, start: float, instance: Instance, budget_ms: float) -> float:
        settings = self.settings
        reserve_ms = settings.reserve_ms + settings.reserve_ms_per_point * instance.n_points
        reserve_ms += settings.reserve_share * budget_ms
        return start + max(0.0, budget_ms - reserve_ms) / 1000.0

    def plan(self, parsed: ParsedRequest, request: RouteRequest | None, budget_ms: float) -> PlanResult:
        """A feasible ordered route within `budget_ms` of compute (see the module docstring)."""
        start = time.perf_counter()
        instance = parsed.instance
        deadline = self._deadline(start, instance, budget_ms)
        mode = request.decoding if request is not None else "auto"
        refine_wanted = request.refine if request is not None else None

        reason = self.out_of_range_reason(instance)
        if reason is not None:
            outcome = self._classical(instance, deadline, refine_wanted is not False, reason)
        else:
            try:
                if mode == "auto":
                    seed = (request.seed or 0) if request is not None else 0
                    outcome = self._auto(instance, start, deadline, refine_wanted, seed)
                else:
                    outcome = self._explicit(instance, request, deadline)
            except DecodingError as err:
                outcome = self._classical(instance, deadline, refine_wanted is not False, str(err))
        return self._result(instance, outcome, start, budget_ms, mode)

    def plan_classical(
        self, parsed: ParsedRequest, budget_ms: float, refine: bool = True, reason: str = "requested"
    ) -> PlanResult:
        """Clarke-Wright (+ refine) through the same deadline and result path (benchmarks, tests)."""
        start = time.perf_counter()
        instance = parsed.instance
        outcome = self._classical(instance, self._deadline(start, instance, budget_ms), refine, reason)
        return self._result(instance, outcome, start, budget_ms, "classical")

    def _result(
        self, instance: Instance, outcome: _Outcome, start: float, budget_ms: float, mode: str
    ) -> PlanResult:
        # refine returns its trips as order_trips leaves them: not ordered again
        trips = outcome.trips if outcome.refined else order_trips(instance, outcome.trips)
        route = trips_to_route(trips)
        problems = route_problems(instance, route)
        if problems:  # never expected: every stage keeps routes feasible
            outcome = self._classical(
                instance, NO_DEADLINE, False, f"the planned route was infeasible: {'; '.join(problems)}"
            )
            route = trips_to_route(order_trips(instance, outcome.trips))
        strategy = outcome.strategy + ("+refine" if outcome.refined else "")
        decoding = {
            "strategy": strategy,
            "width": outcome.width,
            "compute_ms": (time.perf_counter() - start) * 1000.0,
            "budget_ms": budget_ms,
            "refined": outcome.refined,
            "fallback": outcome.fallback,
            "fallback_reason": outcome.fallback_reason,
            "requested": mode,
            "truncated": outcome.truncated,
            "stages": outcome.stages,
            **outcome.extra,
        }
        model = CLASSICAL_MODEL if outcome.fallback else self.model_info
        return PlanResult(route=route, decoding=decoding, model=model)

    def _refine_patience_s(self, instance: Instance) -> float:
        """How long PyVRP may go without a better route before refinement stops early."""
        settings = self.settings
        ms = max(settings.refine_patience_min_ms, settings.refine_patience_ms_per_point * instance.n_points)
        return ms / 1000.0

    def _refined(self, instance: Instance, outcome: _Outcome, deadline: float) -> _Outcome:
        if self._refine is None or deadline <= time.perf_counter():
            return outcome
        t0 = time.perf_counter()
        outcome.trips = self._refine(
            instance,
            outcome.trips,
            deadline,
            method=self.settings.refine_method,
            patience_s=self._refine_patience_s(instance),
        )
        outcome.refined = True  # refine returns ordered trips (`_result` relies on it)
        mission_s = trips_mission_time_s(instance, outcome.trips)
        outcome.stages.append(_stage("refine", t0, instance, outcome.trips, mission_s))
        return outcome

    def _classical(self, instance: Instance, deadline: float, refine: bool, reason: str) -> _Outcome:
        t0 = time.perf_counter()
        trips = clarke_wright_trips(instance)
        outcome = _Outcome(trips, "clarke-wright", None, fallback=True, fallback_reason=reason)
        outcome.stages.append(_stage("clarke-wright", t0, instance, trips))
        return self._refined(instance, outcome, deadline) if refine else outcome

    def _explicit(self, instance: Instance, request: RouteRequest, deadline: float) -> _Outcome:
        strategy = strategy_for(
            request.decoding,
            samples=request.samples,
            beam_width=request.beam_width,
            augment=request.augment,
            seed=request.seed or 0,
        )
        t0 = time.perf_counter()
        context = DecodeContext(self.policy, self.batch_for(instance))
        decoded = strategy.decode(context, deadline)
        outcome = _from_decoded(decoded, context.batch)
        outcome.stages.append(_stage(_label(decoded), t0, instance, decoded.trips, decoded.mission_time_s))
        if request.refine:
            outcome = self._refined(instance, outcome, deadline)
        return outcome

    def _auto(
        self, instance: Instance, start: float, deadline: float, refine_wanted: bool | None, seed: int = 0
    ) -> _Outcome:
        """Greedy, then the largest search that fits, then refine; Clarke-Wright joins as a candidate."""
        settings, costs = self.settings, self.costs
        batch = self.batch_for(instance)
        groups, nodes = batch.groups, batch.n_nodes
        refine = refine_wanted is not False and self._refine is not None
        available_ms = (deadline - start) * 1000.0
        limit = settings.policy_gap_limit_pct
        r_norm = normalised_trip_range(instance)
        overall = self.policy.start_gap(instance.n_points, r_norm) if limit is not None else None
        if overall is not None and overall.gap_pct > limit:
            reason = (
                f"the model's gap to Clarke-Wright for instances like this one (n = {instance.n_points}, "
                f"R/s = {r_norm:.2f}) is {overall.gap_pct:+.1f} % (manifest: {overall.source}), above the "
                f"{limit:+g} % that auto requires of a start"
            )
            return self._classical(instance, deadline, refine, reason)
        greedy_ms = costs.greedy_ms(groups, nodes) * settings.safety
        greedy = self.policy.start_gap(instance.n_points, r_norm, "greedy") if limit is not None else None
        if (
            greedy is not None
            and greedy.gap_pct > limit
            and greedy_ms + self._multistart_ms(batch)
            > available_ms * (settings.search_share if refine else 1.0)
        ):
            reason = (
                f"the budget ({available_ms:.1f} ms to plan) fits greedy decoding but not a multistart search, "
                f"and the model's greedy gap to Clarke-Wright for instances like this one is "
                f"{greedy.gap_pct:+.1f} % (manifest: {greedy.source}), above the {limit:+g} % that auto "
                f"requires of a start"
            )
            return self._classical(instance, deadline, refine, reason)
        share = settings.max_greedy_share if refine else 1.0
        if greedy_ms > available_ms * share:
            reason = (
                f"the budget ({available_ms:.1f} ms to plan) is below the policy's predicted greedy "
                f"time ({greedy_ms:.1f} ms)"
                + (f" / {share:g} (the rest is for refinement)" if share < 1.0 else "")
            )
            return self._classical(instance, deadline, refine, reason)
        stages = []
        t0 = time.perf_counter()
        context = DecodeContext(self.policy, batch)
        best = Greedy().decode(context, deadline)
        stages.append(_stage("greedy", t0, instance, best.trips, best.mission_time_s))
        outcome = _from_decoded(best, batch)
        # Clarke-Wright costs ~1 ms per 50 points: score it too, refine the better start
        classical_s = math.inf
        if settings.classical_candidate and costs.cw_ms(instance.n_points) * settings.safety < _left_ms(
            deadline
        ):
            t0 = time.perf_counter()
            cw_trips = clarke_wright_trips(instance)
            stages.append(_stage("clarke-wright", t0, instance, cw_trips))
            classical_s = stages[-1]["mission_time_s"]
        # a policy search only pays when greedy is already close to the classical start
        promising = best.mission_time_s <= classical_s * (1.0 + settings.search_if_within)
        search_ms = _left_ms(deadline) * (settings.search_share if refine else 1.0)
        search = None
        if not best.truncated and promising:
            search = self._choose_search(batch, search_ms, _longest_rollout_steps(best, batch), seed)
        if search is not None and not cancelled():
            t0 = time.perf_counter()
            found = search.decode(context, t0 + search_ms / 1000.0)
            stages.append(_stage(_label(found), t0, instance, found.trips, found.mission_time_s))
            if found.mission_time_s < best.mission_time_s:
                best = found
                outcome = _from_decoded(best, batch)
        if classical_s < best.mission_time_s:
            outcome = _Outcome(cw_trips, "clarke-wright", None, extra=outcome.extra)
        outcome.stages = stages
        if refine:
            outcome = self._refined(instance, outcome, deadline)
        return outcome

    def _multistart_ms(
        self, batch: RoutingBatch, transforms: int = 1, rollout_steps: float | None = None
    ) -> float:
        """Predicted time (with the safety factor) of multistart over `transforms` symmetric
        maps, for rollouts of `rollout_steps` steps (default: the cost model's greedy length)."""
        costs = self.costs
        groups, nodes = batch.groups, batch.n_nodes
        if rollout_steps is None:
            rollout_steps = costs.steps_per_point * (nodes - 1)
        steps = 1.15 * rollout_steps + 2
        rows = groups * transforms * (nodes - 1)
        enc = costs.encoder_ms(groups * (transforms - 1), nodes) if transforms > 1 else 0.0
        return self.settings.safety * (enc + steps * costs.step_ms(rows, nodes))

    def _choose_search(self, batch: RoutingBatch, budget_ms: float, steps: float, seed: int = 0):
        """The largest search predicted (with the safety factor) to fit `budget_ms`, or None."""
        costs, settings = self.costs, self.settings
        groups, nodes = batch.groups, batch.n_nodes
        points = nodes - 1
        if points >= 2:
            for augment in (True, False):
                if self._multistart_ms(batch, 8 if augment else 1, steps) <= budget_ms:
                    return Multistart(augment=augment)
        steps = 1.15 * steps + 2
        per_sample = settings.safety * steps * costs.step[1] * groups * nodes
        fixed = settings.safety * steps * costs.step[0]
        samples = int((budget_ms - fixed) / per_sample) if per_sample > 0 else 0
        samples = min(samples, settings.max_samples)
        if samples >= settings.min_samples:
            return Sampling(samples=samples, seed=seed)
        return None


def _from_decoded(decoded: Decoded, batch: RoutingBatch) -> _Outcome:
    extra = {"sectors": batch.groups} if batch.groups > 1 else {}
    return _Outcome(decoded.trips, decoded.strategy, decoded.width, decoded.truncated, extra=extra)


def _longest_rollout_steps(decoded: Decoded, batch: RoutingBatch) -> float:
    """Steps the greedy rollout took (the longest problem's, for sector batches)."""
    if batch.groups == 1:
        return float(batch.instance.n_points + len(decoded.trips))
    return float(batch.n_nodes - 1 + math.ceil(len(decoded.trips) / batch.groups) + 1)


def _timed(fn, repeats: int = 3) -> float:
    """Median wall time of fn() in ms."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000.0)
    return float(np.median(times))


def calibrate(policy: OnnxPolicy, rng: np.random.Generator | None = None) -> CostModel:
    """Fit the cost model to timings on this process (encoder and decoder-step grids, greedy length)."""
    rng = rng or np.random.default_rng(0)

    def instance(n: int) -> Instance:
        return Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (n, 2)))

    # encoder: rows x nodes grid
    enc_x, enc_y = [], []
    for rows, n in ((1, 20), (1, 100), (1, 200), (8, 50), (4, 150)):
        batch = RoutingBatch.whole(instance(n))
        coords = np.repeat(batch.policy_coords(1), rows, axis=0)
        range_norm = np.repeat(batch.range_norm, rows)
        ms = _timed(lambda c=coords, r=range_norm: policy.encode(c, r))
        nodes = n + 1
        enc_x.append([1.0, rows * nodes, rows * nodes * nodes])
        enc_y.append(ms)
    encoder = _nonnegative_fit(np.array(enc_x), np.array(enc_y))

    # decoder steps: full rollouts at several rollouts x nodes, timed per step
    step_x, step_y, lengths = [], [], []
    for strategy, n in ((Greedy(), 20), (Greedy(), 100), (Multistart(False), 40), (Sampling(64), 100)):
        inst = instance(n)
        context = DecodeContext(policy, RoutingBatch.whole(inst))
        context.cache(strategy.transforms if isinstance(strategy, Multistart) else 1)
        t0 = time.perf_counter()
        decoded = strategy.decode(context)
        ms = (time.perf_counter() - t0) * 1000.0
        rows = {Greedy: 1, Multistart: n, Sampling: 64}[type(strategy)]
        steps = n + len(decoded.trips) if rows == 1 else 1.1 * (n + len(decoded.trips))
        step_x.append([1.0, rows * (n + 1)])
        step_y.append(ms / steps)
        if rows == 1:
            lengths.append(steps / n)
    step = _nonnegative_fit(np.array(step_x), np.array(step_y))

    # beam: per-step overhead against the plain step
    n = 60
    context = DecodeContext(policy, RoutingBatch.whole(instance(n)))
    context.cache(1)
    t0 = time.perf_counter()
    decoded = BeamSearch(32).decode(context)
    beam_step_ms = (time.perf_counter() - t0) * 1000.0 / (n + len(decoded.trips))
    plain = step[0] + step[1] * 32 * (n + 1)
    # Clarke-Wright: linear in n over the sizes the service sees
    cw_x, cw_y = [], []
    for n in (100, 400):
        inst = instance(n)
        cw_x.append([1.0, n])
        cw_y.append(_timed(lambda i=inst: clarke_wright_trips(i), repeats=2))
    clarke_wright = _nonnegative_fit(np.array(cw_x), np.array(cw_y))
    return CostModel(
        clarke_wright=(float(clarke_wright[0]), float(clarke_wright[1])),
        encoder=(float(encoder[0]), float(encoder[1]), float(encoder[2])),
        step=(float(step[0]), float(step[1])),
        beam_factor=float(max(1.0, beam_step_ms / plain)),
        steps_per_point=float(max(lengths) * 1.1),
        calibrated=True,
    )


def _nonnegative_fit(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least squares on relative error with non-negative coefficients (drops negative terms)."""
    weights = 1.0 / np.maximum(y, 1e-3)
    active = list(range(x.shape[1]))
    while True:
        coef, *_ = np.linalg.lstsq(x[:, active] * weights[:, None], y * weights, rcond=None)
        if (coef >= 0).all() or len(active) == 1:
            full = np.zeros(x.shape[1])
            full[active] = np.maximum(coef, 0.0)
            return full
        active.pop(int(np.argmin(coef)))
