"""The methods compared, each timed as wall clock around one call that returns a route.

Policy methods go through `LearnedPlanner.plan(instance, options, budget)`, the planner
the service uses (fixed strategies with the paper's widths and no refinement, `auto`
at an explicit budget); the clock covers everything inside the planner (encoding,
decoding, refinement, ordering). Classical methods are called straight: Clarke-Wright,
Clarke-Wright then our local search to a local optimum, and the OR-Tools and PyVRP
adapters at a time limit that includes building their model. Every timed call gets its
own copy of the instance (`unshared`), so no method finds work an earlier one cached
on it (distances, neighbour lists), as in the service, where each request builds its
own. A solver that finds no
feasible route in time (`SolverTimeout`) counts as unsolved; anything else it raises
stops the benchmark.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchmarks.instances import BenchInstance


def unshared(instance):
    """A copy of `instance` with nothing computed on it yet (cached properties, neighbour lists)."""
    return dataclasses.replace(instance)


POLICY_FAMILIES = ("greedy", "sample", "beam", "multistart", "auto")
PEER_FAMILIES = ("hgs", "vroom", "alns")  # benchmarks/peers: not in the service
CLASSICAL_FAMILIES = ("cw", "cw+ls", "ortools", "pyvrp", *PEER_FAMILIES)
FAMILIES = POLICY_FAMILIES + CLASSICAL_FAMILIES
BUDGETED_FAMILIES = ("auto", "ortools", "pyvrp", *PEER_FAMILIES)
PAPER_SAMPLES = 1280
PAPER_BEAM_WIDTH = 1000


@dataclass(frozen=True)
class Method:
    """One column of the comparison: a family at a budget (ms), optionally on fewer instances."""

    family: str
    budget_ms: float | None = None
    max_ordinal: int | None = None  # long runs: only the first instances of each (preset, size)

    @property
    def name(self) -> str:
        return self.family if self.budget_ms is None else f"{self.family}@{self.budget_ms:g}ms"

    @property
    def is_policy(self) -> bool:
        return self.family in POLICY_FAMILIES

    def applies_to(self, bench: BenchInstance) -> bool:
        return self.max_ordinal is None or bench.ordinal < self.max_ordinal


@dataclass
class Outcome:
    route: list[int] | None  # None: unsolved in time
    wall_s: float
    strategy: str | None = None  # what the planner says it ran
    fallback: bool = False
    note: str | None = None
    cpu_s: float | None = None  # this process's CPU time over the call (all its threads)


def build_methods(
    families, budgets_ms, long_budget_ms: float | None = None, long_instances: int | None = None
) -> list[Method]:
    """Methods in table order: policy families, then classical; budgeted ones at every budget."""
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        raise ValueError(f"unknown method(s) {', '.join(unknown)}; choose from {', '.join(FAMILIES)}")
    methods = []
    for family in FAMILIES:
        if family not in families:
            continue
        if family not in BUDGETED_FAMILIES:
            methods.append(Method(family))
            continue
        methods += [Method(family, float(b)) for b in budgets_ms]
        if long_budget_ms and family != "auto" and float(long_budget_ms) not in map(float, budgets_ms):
            methods.append(Method(family, float(long_budget_ms), long_instances))
    return methods


def unavailable(methods: list[Method]) -> dict[str, str]:
    """Peer families among `methods` whose package is missing here, each with why."""
    from benchmarks.peers import missing_package

    found = {}
    for family in dict.fromkeys(m.family for m in methods if m.family in PEER_FAMILIES):
        reason = missing_package(family)
        if reason:
            found[family] = reason
    return found


@dataclass
class Runner:
    """Runs methods on instances; loads the planner on first use and warms every solver up."""

    model_dir: Path = Path("checkpoints")
    threads: int = 1
    fixed_budget_ms: float = 60000.0
    samples: int = PAPER_SAMPLES
    beam_width: int = PAPER_BEAM_WIDTH
    _planner: Any = None
    _parsed: dict[str, Any] = field(default_factory=dict)
    model_info: dict[str, Any] = field(default_factory=dict)

    def load_planner(self):
        if self._planner is None:
            from service.api.planning import resolve_model_dir
            from service.planning.learned import LearnedPlanner

            planner = LearnedPlanner.load(resolve_model_dir(Path(self.model_dir)), self.threads)
            planner.warm_up()
            self.model_info = planner.model.to_dict()
            self._planner = planner
        return self._planner

    def warm_up(self, methods: list[Method]) -> None:
        """One untimed call of every method family on a tiny instance (imports, JIT-free caches)."""
        from benchmarks.instances import make_instance

        tiny = make_instance("uniform-centre", 12, 10**6)
        for family in {m.family for m in methods}:
            self.run(Method(family, 50.0 if family in BUDGETED_FAMILIES else None), tiny)
        self._parsed.clear()

    def request_payload(self, bench: BenchInstance, method: Method) -> dict[str, Any]:
        coords = bench.instance.coords_m.tolist()
        charger = bench.instance.charger
        payload: dict[str, Any] = {
            "base": {"x": coords[0][0], "y": coords[0][1]},
            "points": [{"x": x, "y": y} for x, y in coords[1:]],
            "charger": {"max_charge_power_w": charger.max_charge_power_w},
            "seed": bench.index % (2**32),
        }
        if method.family == "auto":
            payload.update(decoding="auto", latency_budget_ms=method.budget_ms)
        else:
            payload.update(decoding=method.family, latency_budget_ms=self.fixed_budget_ms, refine=False)
            if method.family == "sample":
                payload["samples"] = self.samples
            elif method.family == "beam":
                payload["beam_width"] = self.beam_width
            elif method.family == "multistart":
                payload["augment"] = True
        return payload

    def _parsed_request(self, bench: BenchInstance, request):
        """The planner's parsed request, built once per instance (not timed)."""
        parsed = self._parsed.get(bench.key)
        if parsed is None:
            import numpy as np

            from service.api.convert import request_to_instance

            parsed = request_to_instance(request, max_points=max(1000, bench.n))
            same = np.array_equal(parsed.instance.coords_m, bench.instance.coords_m)
            if not same or parsed.instance.charger != bench.instance.charger:
                raise AssertionError(f"{bench.key}: the request does not rebuild the benchmark instance")
            self._parsed = {bench.key: parsed}
        return parsed

    def run(self, method: Method, bench: BenchInstance) -> Outcome:
        cpu_start = time.process_time()
        if method.is_policy:
            outcome = self._run_policy(method, bench)
        else:
            outcome = self._run_classical(method, bench)
        outcome.cpu_s = time.process_time() - cpu_start
        return outcome

    def _run_policy(self, method: Method, bench: BenchInstance) -> Outcome:
        from service.api.convert import plan_options
        from service.api.schemas import RouteRequest
        from service.timing import Budget

        planner = self.load_planner()
        request = RouteRequest.model_validate(self.request_payload(bench, method))
        parsed = self._parsed_request(bench, request)
        instance = unshared(parsed.instance)
        start = time.perf_counter()
        result = planner.plan(instance, plan_options(request), Budget.start(request.latency_budget_ms, start))
        wall_s = time.perf_counter() - start
        decoding = result.decoding
        return Outcome(
            list(result.route),
            wall_s,
            strategy=decoding.strategy,
            fallback=decoding.fallback,
            note=decoding.fallback_reason,
        )

    def _run_classical(self, method: Method, bench: BenchInstance) -> Outcome:
        from service.solvers.errors import SolverTimeout

        instance = unshared(bench.instance)
        start = time.perf_counter()
        try:
            if method.family == "cw":
                from service.solvers.clarke_wright import solve_clarke_wright

                route = solve_clarke_wright(instance)
            elif method.family == "cw+ls":
                from service.core.trips import trips_to_route
                from service.solvers.clarke_wright import clarke_wright_trips
                from service.solvers.local_search import local_search

                route = trips_to_route(local_search(instance, clarke_wright_trips(instance)))
            elif method.family == "ortools":
                from service.solvers.ortools_adapter import solve_ortools

                route = solve_ortools(instance, time_limit_ms=method.budget_ms, seed=bench.index)
            elif method.family == "pyvrp":
                from service.solvers.pyvrp_adapter import solve_pyvrp

                route = solve_pyvrp(instance, time_limit_ms=method.budget_ms, seed=bench.index)
            elif method.family in PEER_FAMILIES:
                from benchmarks.peers import solve_peer

                route = solve_peer(method.family, instance, method.budget_ms, seed=bench.index)
            else:
                raise ValueError(f"unknown classical method {method.family!r}")
        except SolverTimeout as err:
            return Outcome(None, time.perf_counter() - start, strategy=method.family, note=str(err))
        return Outcome(route, time.perf_counter() - start, strategy=method.family)
