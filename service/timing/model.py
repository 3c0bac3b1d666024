"""The measured timing constants of planning, read from one versioned table (timing_model.json).

Each constant there says where it was measured; code asks `TIMING` and keeps no timing
number of its own. A re-measurement is an edit of the table and of its `version`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

TABLE = Path(__file__).with_name("timing_model.json")


@dataclass(frozen=True)
class LinearMs:
    """fixed + per_point x n milliseconds, at most `cap_ms`."""

    fixed_ms: float
    per_point_ms: float
    cap_ms: float = float("inf")

    def ms(self, n_points: int) -> float:
        return min(self.fixed_ms + self.per_point_ms * n_points, self.cap_ms)

    def s(self, n_points: int) -> float:
        return self.ms(n_points) / 1000.0


@dataclass(frozen=True)
class CostModelDefaults:
    encoder_ms: tuple[float, float, float]
    step_ms: tuple[float, float]
    beam_factor: float
    steps_per_point: float
    clarke_wright_ms: tuple[float, float]


@dataclass(frozen=True)
class CostModelPace:
    """How the cost model's pace (wall over CPU time) follows the plans (service/planning/costs.py)."""

    weight: float
    min: float
    max: float
    min_cpu_ms: float


@dataclass(frozen=True)
class CostModelSpeed:
    """How the cost model's speed (observed CPU time over the fit's) follows the plans
    (service/planning/costs.py)."""

    weight: float
    min: float
    max: float
    min_fitted_ms: float


@dataclass(frozen=True)
class UncutPaceSettings:
    """How the predictions of PyVRP's uncut steps follow the machine (service/solvers/uncut_pace.py)."""

    weight: float
    min: float
    max: float
    min_predicted_ms: float
    half_life_s: float


@dataclass(frozen=True)
class TimingModel:
    version: str
    plan_overrun: LinearMs
    plan_overrun_share: float
    response_reserve: LinearMs
    pyvrp_overrun: LinearMs
    pyvrp_setup_small: LinearMs
    pyvrp_setup_large: LinearMs
    pyvrp_setup_small_max_points: int
    local_search_leaves_pyvrp_setups: float
    pyvrp_exhaustive_pass: LinearMs
    pyvrp_cold_start_min_ms: float
    pyvrp_cold_start_per_point_ms: float
    pyvrp_pass_first_per_point_trip_ms: dict[int, float]  # by PyVRP's neighbourhood size
    pyvrp_pass_first_share: float
    fewer_trips_min_points: int
    fewer_trips_min_ms: float
    fewer_trips_share: float
    refine_patience_min_ms: float
    refine_patience_per_point_ms: float
    first_trip_attach: LinearMs
    incumbent_repair: LinearMs
    wide_search_min: LinearMs
    fleet_response_reserve: LinearMs
    prediction_safety: float
    search_rollout_steps_factor: float
    calibration_rollout_steps_factor: float
    cost_model_defaults: CostModelDefaults
    cost_model_pace: CostModelPace
    cost_model_speed: CostModelSpeed
    pyvrp_uncut_pace: UncutPaceSettings

    def plan_reserve_ms(self, n_points: int, budget_ms: float) -> float:
        """What the planner keeps back from its deadline for the plan's own overrun."""
        return self.plan_overrun.ms(n_points) + self.plan_overrun_share * budget_ms

    def pyvrp_setup_s(self, n_points: int) -> float:
        small = n_points <= self.pyvrp_setup_small_max_points
        return (self.pyvrp_setup_small if small else self.pyvrp_setup_large).s(n_points)

    def pyvrp_cold_start_min_s(self, n_points: int) -> float:
        return max(self.pyvrp_cold_start_min_ms, self.pyvrp_cold_start_per_point_ms * n_points) / 1000.0

    def refine_patience_s(self, n_points: int) -> float:
        return max(self.refine_patience_min_ms, self.refine_patience_per_point_ms * n_points) / 1000.0


def load_timing_model(path: str | Path = TABLE) -> TimingModel:
    table = json.loads(Path(path).read_text())
    c = table["constants"]

    def value(name: str) -> float:
        return float(c[name]["value"])

    overrun, setup, cold, fewer, patience = (
        c["plan_overrun"],
        c["pyvrp_setup"],
        c["pyvrp_cold_start"],
        c["fewer_trips"],
        c["refine_patience"],
    )
    pass_first = c["pyvrp_pass_first"]
    costs = c["cost_model_defaults"]
    return TimingModel(
        version=str(table["version"]),
        plan_overrun=LinearMs(overrun["fixed_ms"], overrun["per_point_ms"]),
        plan_overrun_share=float(overrun["share"]),
        response_reserve=LinearMs(c["response_reserve"]["fixed_ms"], c["response_reserve"]["per_point_ms"]),
        pyvrp_overrun=LinearMs(
            c["pyvrp_overrun"]["fixed_ms"], c["pyvrp_overrun"]["per_point_ms"], c["pyvrp_overrun"]["cap_ms"]
        ),
        pyvrp_setup_small=LinearMs(setup["small_fixed_ms"], setup["small_per_point_ms"]),
        pyvrp_setup_large=LinearMs(setup["large_fixed_ms"], setup["large_per_point_ms"]),
        pyvrp_setup_small_max_points=int(setup["small_max_points"]),
        local_search_leaves_pyvrp_setups=value("local_search_leaves_pyvrp_setups"),
        pyvrp_exhaustive_pass=LinearMs(0.0, c["pyvrp_exhaustive_pass"]["per_point_ms"]),
        pyvrp_cold_start_min_ms=float(cold["min_ms"]),
        pyvrp_cold_start_per_point_ms=float(cold["per_point_ms"]),
        pyvrp_pass_first_per_point_trip_ms={
            int(k): float(v) for k, v in pass_first["per_point_trip_ms"].items()
        },
        pyvrp_pass_first_share=float(pass_first["share"]),
        fewer_trips_min_points=int(fewer["min_points"]),
        fewer_trips_min_ms=float(fewer["min_ms"]),
        fewer_trips_share=float(fewer["share"]),
        refine_patience_min_ms=float(patience["min_ms"]),
        refine_patience_per_point_ms=float(patience["per_point_ms"]),
        first_trip_attach=LinearMs(
            c["first_trip_attach"]["fixed_ms"], c["first_trip_attach"]["per_point_ms"]
        ),
        incumbent_repair=LinearMs(c["incumbent_repair"]["fixed_ms"], c["incumbent_repair"]["per_point_ms"]),
        wide_search_min=LinearMs(c["wide_search_min"]["fixed_ms"], c["wide_search_min"]["per_point_ms"]),
        fleet_response_reserve=LinearMs(
            c["fleet_response_reserve"]["fixed_ms"], c["fleet_response_reserve"]["per_point_ms"]
        ),
        prediction_safety=value("prediction_safety"),
        search_rollout_steps_factor=value("search_rollout_steps_factor"),
        calibration_rollout_steps_factor=value("calibration_rollout_steps_factor"),
        cost_model_defaults=CostModelDefaults(
            encoder_ms=tuple(costs["encoder_ms"]),
            step_ms=tuple(costs["step_ms"]),
            beam_factor=float(costs["beam_factor"]),
            steps_per_point=float(costs["steps_per_point"]),
            clarke_wright_ms=tuple(costs["clarke_wright_ms"]),
        ),
        cost_model_pace=CostModelPace(
            **{k: float(v) for k, v in c["cost_model_pace"].items() if k != "measured"}
        ),
        cost_model_speed=CostModelSpeed(
            **{k: float(v) for k, v in c["cost_model_speed"].items() if k != "measured"}
        ),
        pyvrp_uncut_pace=UncutPaceSettings(
            **{k: float(v) for k, v in c["pyvrp_uncut_pace"].items() if k != "measured"}
        ),
    )


TIMING = load_timing_model()
