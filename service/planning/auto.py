"""`decoding: auto`: how the learned planner spends a budget.

Greedy first (one batched pass) and Clarke-Wright (~1 ms per 50 points) as a second
start; when greedy is within `search_if_within` of it, the largest policy search the
cost model says fits `search_share` of what is left (multistart over the 8 symmetric
transforms, multistart without them, or sampling); then refinement from the best start
to the deadline. Clarke-Wright + refinement answers instead:

- as a fallback (`fallback: true`, the model could not be used) when the predicted greedy
  time does not fit `max_greedy_share` of the budget;
- as a choice (`fallback: false`, `reason` says why) when the manifest's held-out figures
  say the model is behind Clarke-Wright on instances like this one
  (`policy_gap_limit_pct`; `OnnxPolicy.start_gap`), or the budget fits greedy but no
  multistart search and greedy alone is behind; and when Clarke-Wright's start turns out
  shorter than the policy's best.

With a decoding-value table in the manifest (`service.planning.value_table`, measured for
these ONNX files), the table decides instead (`plan_by_value`): among the choices whose
predicted time fits (`choice_fits`), the one with the lowest expected gap for the request's
size band, range band and budget runs, a policy decoding only when its lead over Clarke-Wright
exceeds its standard error (`value_table.pick`); `classical` when that is Clarke-Wright (a
choice, `fallback: false`), a fallback only when no policy decoding fits the budget.
"""

from __future__ import annotations

import math
import time
from typing import Protocol

from service.cancellation import cancelled
from service.core.features import normalised_trip_range
from service.core.instance import Instance
from service.inference.decoding import BeamSearch, DecodeContext, Decoded, Greedy, Multistart, Sampling
from service.inference.onnx_policy import OnnxPolicy
from service.inference.problems import RoutingBatch
from service.planning.costs import CostModel
from service.planning.options import PlanOptions
from service.planning.outcome import Outcome, decoded_label, decoded_outcome, stage
from service.planning.value_table import CHOICES, CLASSICAL, Expected, ValueTable, choice_strategy, pick
from service.solvers.sweep import START_LABELS
from service.timing import TIMING, Budget


class LearnedPlanner(Protocol):
    """What auto needs of the learned planner (`service.planning.learned.LearnedPlanner`)."""

    policy: OnnxPolicy
    costs: CostModel
    value_table: ValueTable | None

    @property
    def settings(self): ...

    def batch_for(self, instance: Instance) -> RoutingBatch: ...

    def fallback(self, instance: Instance, budget: Budget, refine_trips: bool, reason: str) -> Outcome: ...

    def classical_choice(
        self, instance: Instance, budget: Budget, refine_trips: bool, reason: str
    ) -> Outcome: ...

    def refined(self, instance: Instance, outcome: Outcome, budget: Budget) -> Outcome: ...


def plan_auto(
    planner: LearnedPlanner, instance: Instance, started: float, budget: Budget, options: PlanOptions
) -> Outcome:
    """Greedy, then the largest search that fits, then refine; Clarke-Wright joins as a candidate."""
    refine = options.refine is not False
    batch = planner.batch_for(instance)
    available_ms = (budget.deadline - started) * 1000.0
    if planner.value_table is not None:
        return plan_by_value(planner, planner.value_table, instance, batch, available_ms, budget, options)
    reason = _classical_is_better(planner, instance, batch, available_ms, refine)
    if reason is not None:
        return planner.classical_choice(instance, budget, refine, reason)
    reason = _greedy_does_not_fit(planner, batch, available_ms, refine)
    if reason is not None:
        return planner.fallback(instance, budget, refine, reason)
    settings = planner.settings
    context = DecodeContext(planner.policy, batch)
    stages = []
    best = decode_stage(planner, context, Greedy(), budget.deadline, stages, label="greedy")
    outcome = decoded_outcome(best, batch)
    classical_s, classical_trips, start_name = _classical_start(planner, instance, budget, stages)
    # a policy search only pays when greedy is already close to the classical start
    promising = best.mission_time_s <= classical_s * (1.0 + settings.search_if_within)
    search_budget = budget.split(settings.search_share) if refine else budget
    search = None
    if not best.truncated and promising:
        steps = _longest_rollout_steps(best, batch)
        search = choose_search(planner, batch, search_budget.left_ms(), steps, options.seed)
    if search is not None and not cancelled():
        found = decode_stage(planner, context, search, search_budget.deadline, stages)
        if found.mission_time_s < best.mission_time_s:
            best = found
            outcome = decoded_outcome(best, batch)
    if classical_s < best.mission_time_s:
        reason = (
            f"{START_LABELS[start_name]} ({classical_s:.1f} s) was shorter than the policy's best "
            f"({best.mission_time_s:.1f} s, {decoded_label(best)})"
        )
        outcome = Outcome(classical_trips, start_name, sectors=outcome.sectors, reason=reason)
    outcome.stages = stages
    return planner.refined(instance, outcome, budget) if refine else outcome


def plan_by_value(
    planner: LearnedPlanner,
    table: ValueTable,
    instance: Instance,
    batch: RoutingBatch,
    available_ms: float,
    budget: Budget,
    options: PlanOptions,
) -> Outcome:
    """The table's pick (`value_table.pick`) among the choices that fit, run through `run_choice`."""
    refine = options.refine is not False
    if not choice_fits(planner, batch, "greedy", available_ms, refine):  # the cheapest decoding
        return planner.fallback(
            instance,
            budget,
            refine,
            f"the budget ({available_ms:.1f} ms to plan) fits none of the policy's decodings "
            "(greedy, the cheapest, is predicted not to fit)",
        )
    band = table.band_for(instance.n_points, normalised_trip_range(instance))
    fitting = [
        expected
        for choice in CHOICES
        if (expected := table.expected(band, choice, budget.total_ms, refine)) is not None
        and choice_fits(planner, batch, choice, available_ms, refine)
    ]
    policy_choices = [e for e in fitting if e.choice != CLASSICAL]
    if not policy_choices:
        return planner.fallback(
            instance,
            budget,
            refine,
            f"the budget ({available_ms:.1f} ms to plan) fits none of the policy's decodings "
            f"(predicted times, {band.label})",
        )
    best, within_noise = pick(fitting)
    runner_up = min((e for e in fitting if e is not best), key=lambda e: e.gap_pct, default=None)
    reason = _value_reason(band, best, runner_up, within_noise)
    return run_choice(planner, instance, batch, best.choice, budget, refine, options.seed, reason)


def _value_reason(band, best: Expected, runner_up: Expected | None, within_noise: list[Expected]) -> str:
    text = f"decoding-value table ({band.label}): {best.choice} expected {best.gap_pct:+.2f} % at {best.at}"
    if runner_up is not None:
        text += f", next {runner_up.choice} {runner_up.gap_pct:+.2f} %"
    if within_noise:
        passed = ", ".join(f"{e.choice} {e.gap_pct:+.2f} ± {e.lead_se_pct:.2f} %" for e in within_noise)
        text += f"; passed over, a lead within its standard error: {passed}"
    return text


def choice_fits(
    planner: LearnedPlanner, batch: RoutingBatch, choice: str, available_ms: float, refine: bool
) -> bool:
    """Whether the choice's start is predicted (with the safety factor) to fit the share of the
    planning time a start may take (`max_greedy_share` with refinement, all of it without)."""
    share = planner.settings.max_greedy_share if refine else 1.0
    cw_ms = planner.costs.cw_ms(batch.instance.n_points) * TIMING.prediction_safety
    strategy = choice_strategy(choice)
    if strategy is None:
        needed_ms = cw_ms
    else:
        needed_ms = predicted_ms(planner, batch, strategy)
        if planner.settings.classical_candidate:
            needed_ms += cw_ms
    return needed_ms <= available_ms * share


def run_choice(
    planner: LearnedPlanner,
    instance: Instance,
    batch: RoutingBatch,
    choice: str,
    budget: Budget,
    refine: bool,
    seed: int = 0,
    reason: str | None = None,
) -> Outcome:
    """One choice of the value table as `auto` runs it: Clarke-Wright alone (`classical`), or
    the choice's decoding with Clarke-Wright as a second start; the better start, refined to
    the deadline when `refine`."""
    strategy = choice_strategy(choice, seed)
    if strategy is None:
        return planner.classical_choice(instance, budget, refine, reason or "requested")
    stages: list = []
    context = DecodeContext(planner.policy, batch)
    decode_budget = budget.split(planner.settings.max_greedy_share) if refine else budget
    decoded = decode_stage(planner, context, strategy, decode_budget.deadline, stages)
    outcome = decoded_outcome(decoded, batch)
    outcome.reason = reason
    classical_s, classical_trips, start_name = _classical_start(planner, instance, budget, stages)
    if classical_s < decoded.mission_time_s:
        outcome = Outcome(
            classical_trips,
            start_name,
            sectors=outcome.sectors,
            reason=(reason + "; " if reason else "")
            + f"{START_LABELS[start_name]} ({classical_s:.1f} s) was shorter than {decoded_label(decoded)}'s "
            f"({decoded.mission_time_s:.1f} s)",
        )
    outcome.stages = stages
    return planner.refined(instance, outcome, budget) if refine else outcome


def decode_stage(
    planner: LearnedPlanner, context: DecodeContext, strategy, deadline: float, stages: list, label=None
) -> Decoded:
    """Run one decoding as a plan's stage (appended to `stages`, named `label` or the decoding's
    label); a complete greedy decode of one group tells the cost model how fast it ran."""
    t0, cpu_0 = time.perf_counter(), time.thread_time()
    decoded = strategy.decode(context, deadline)
    cpu_ms = (time.thread_time() - cpu_0) * 1000.0
    batch = context.batch
    if isinstance(strategy, Greedy) and batch.groups == 1 and not decoded.truncated:
        steps = batch.instance.n_points + len(decoded.trips)  # a visit per point, a return per trip
        planner.costs.observe_greedy(batch.n_nodes, steps, cpu_ms)
    name = label or decoded_label(decoded)
    stages.append(stage(name, t0, batch.instance, decoded.trips, decoded.mission_time_s))
    return decoded


def _classical_start(planner: LearnedPlanner, instance: Instance, budget: Budget, stages: list):
    """The classical start's (`ClassicalPlanner.start`: Clarke-Wright, or the sweep on large
    short-trip missions with a short budget) mission time, trips and name when it fits what is
    left (else inf, None, None). Both are predicted by Clarke-Wright's fit: at n = 1000 with
    the base at a corner the sweep took 16-34 ms where Clarke-Wright took 24-32 ms."""
    predicted_ms = planner.costs.cw_ms(instance.n_points) * TIMING.prediction_safety
    left_ms = budget.left_ms()
    if not planner.settings.classical_candidate or predicted_ms >= left_ms:
        return math.inf, None, None
    name, trips, started = planner.classical.start(instance, left_ms)
    stages.append(started)
    return started.mission_time_s, trips, name


def _greedy_does_not_fit(
    planner: LearnedPlanner, batch: RoutingBatch, available_ms: float, refine: bool
) -> str | None:
    """Why the model cannot be used in this budget (None: greedy fits)."""
    greedy_ms = planner.costs.greedy_ms(batch.groups, batch.n_nodes) * TIMING.prediction_safety
    share = planner.settings.max_greedy_share if refine else 1.0
    if greedy_ms <= available_ms * share:
        return None
    return (
        f"the budget ({available_ms:.1f} ms to plan) is below the policy's predicted greedy "
        f"time ({greedy_ms:.1f} ms)" + (f" / {share:g} (the rest is for refinement)" if share < 1.0 else "")
    )


def _classical_is_better(
    planner: LearnedPlanner, instance: Instance, batch: RoutingBatch, available_ms: float, refine: bool
) -> str | None:
    """Why the manifest's held-out figures say Clarke-Wright is the better start for instances
    like this one in this budget (None: the policy's start is worth trying)."""
    settings, limit = planner.settings, planner.settings.policy_gap_limit_pct
    if limit is None:
        return None
    r_norm = normalised_trip_range(instance)
    n = instance.n_points
    overall = planner.policy.start_gap(n, r_norm)
    if overall is not None and overall.gap_pct > limit:
        return (
            f"the model's gap to Clarke-Wright for instances like this one (n = {n}, "
            f"R/s = {r_norm:.2f}) is {overall.gap_pct:+.1f} % (manifest: {overall.source}), above the "
            f"{limit:+g} % that auto requires of a start"
        )
    greedy_ms = planner.costs.greedy_ms(batch.groups, batch.n_nodes) * TIMING.prediction_safety
    greedy = planner.policy.start_gap(n, r_norm, "greedy")
    search_ms = available_ms * (settings.search_share if refine else 1.0)
    if (
        greedy is not None
        and greedy.gap_pct > limit
        and greedy_ms + multistart_ms(planner, batch) > search_ms
    ):
        return (
            f"the budget ({available_ms:.1f} ms to plan) fits greedy decoding but not a multistart search, "
            f"and the model's greedy gap to Clarke-Wright for instances like this one is "
            f"{greedy.gap_pct:+.1f} % (manifest: {greedy.source}), above the {limit:+g} % that auto "
            f"requires of a start"
        )
    return None


def multistart_ms(
    planner: LearnedPlanner, batch: RoutingBatch, transforms: int = 1, rollout_steps: float | None = None
) -> float:
    """Predicted time (with the safety factor) of multistart over `transforms` symmetric
    maps, for rollouts of `rollout_steps` steps (default: the cost model's greedy length)."""
    costs = planner.costs
    groups, nodes = batch.groups, batch.n_nodes
    if rollout_steps is None:
        rollout_steps = costs.steps_per_point * (nodes - 1)
    steps = TIMING.search_rollout_steps_factor * rollout_steps + 2
    rows = groups * transforms * (nodes - 1)
    enc = costs.encoder_ms(groups * (transforms - 1), nodes) if transforms > 1 else 0.0
    return TIMING.prediction_safety * (enc + steps * costs.step_ms(rows, nodes))


def predicted_ms(planner: LearnedPlanner, batch: RoutingBatch, strategy) -> float:
    """Predicted time (with the safety factor) of one explicit strategy on `batch`."""
    costs, nodes, groups = planner.costs, batch.n_nodes, batch.groups
    greedy_steps = costs.steps_per_point * (nodes - 1) + 2
    if isinstance(strategy, Greedy):
        return TIMING.prediction_safety * costs.greedy_ms(groups, nodes)
    if isinstance(strategy, Multistart):
        return multistart_ms(planner, batch, strategy.transforms)
    steps = TIMING.search_rollout_steps_factor * greedy_steps
    if isinstance(strategy, Sampling):
        rows = groups * strategy.samples
        return TIMING.prediction_safety * (
            costs.encoder_ms(groups, nodes) + steps * costs.step_ms(rows, nodes)
        )
    if isinstance(strategy, BeamSearch):
        rows = groups * strategy.beam_width
        step_ms = costs.step_ms(rows, nodes) * costs.beam_factor
        return TIMING.prediction_safety * (costs.encoder_ms(groups, nodes) + steps * step_ms)
    raise TypeError(f"no prediction for {strategy!r}")


def choose_search(
    planner: LearnedPlanner, batch: RoutingBatch, budget_ms: float, steps: float, seed: int = 0
):
    """The largest search predicted (with the safety factor) to fit `budget_ms`, or None."""
    costs, settings = planner.costs, planner.settings
    groups, nodes = batch.groups, batch.n_nodes
    if nodes - 1 >= 2:
        for augment in (True, False):
            if multistart_ms(planner, batch, 8 if augment else 1, steps) <= budget_ms:
                return Multistart(augment=augment)
    steps = TIMING.search_rollout_steps_factor * steps + 2
    fixed_step_ms = costs.step_ms(0, nodes)
    per_sample = TIMING.prediction_safety * steps * (costs.step_ms(groups, nodes) - fixed_step_ms)
    fixed = TIMING.prediction_safety * steps * fixed_step_ms
    samples = int((budget_ms - fixed) / per_sample) if per_sample > 0 else 0
    samples = min(samples, settings.max_samples)
    if samples >= settings.min_samples:
        return Sampling(samples=samples, seed=seed)
    return None


def _longest_rollout_steps(decoded: Decoded, batch: RoutingBatch) -> float:
    """Steps the greedy rollout took (the longest problem's, for sector batches)."""
    if batch.groups == 1:
        return float(batch.instance.n_points + len(decoded.trips))
    return float(batch.n_nodes - 1 + math.ceil(len(decoded.trips) / batch.groups) + 1)
