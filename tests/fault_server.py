"""`uav-route serve` with a stand-in learned planner, for the fault tests (tests/test_faults.py).

    python tests/fault_server.py --port 8123 [other serve flags]

The stand-in spins on the CPU for the whole planner budget it is given, checking
`Budget.expired()` (cancellation included) between slices as the real decoding loop does, then answers
one trip per point (always feasible). So a request's duration is its `latency_budget_ms`,
whatever the machine, and a cancelled request stops spinning at once.
"""

from __future__ import annotations

import sys
import time
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from service.core.trips import trips_to_route  # noqa: E402
from service.planning import DecodingReport, ModelInfo, PlanResult  # noqa: E402


class SpinningPlanner:
    model = ModelInfo("spinning-test-planner", "1")

    @classmethod
    def load(cls, model_dir, threads=1):
        return cls()

    def warm_up(self) -> None:
        pass

    def plan(self, instance, options, budget):
        start = time.perf_counter()
        while not budget.expired():
            sum(i * i for i in range(2000))  # ~0.1 ms of pure-Python work
        n = instance.n_points
        compute_ms = (time.perf_counter() - start) * 1000.0
        decoding = DecodingReport("greedy", compute_ms=compute_ms, budget_ms=budget.total_ms, width=1)
        return PlanResult(trips_to_route([[i] for i in range(1, n + 1)]), decoding, self.model)


def main() -> int:
    module = types.ModuleType("service.planning.learned")
    module.LearnedPlanner = SpinningPlanner
    sys.modules["service.planning.learned"] = module
    from service.cli import main as cli_main

    return cli_main(["serve", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
