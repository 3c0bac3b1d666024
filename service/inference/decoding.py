"""Decoding strategies over the ONNX policy: greedy, sampling, beam search, multistart.

The public entry of the decoder; the parts live in one module each:

- `service.inference.contract`: what a strategy takes and returns (`DecodeContext`, the
  policy and problem batch with encoder outputs computed once; `Decoded`; `DecodingError`).
- `service.inference.rollouts`: the rollout engine. The numpy loop steps a batch of rollouts
  with the masks and moves of `service.core.state` and one decoder call per step;
  `service.inference.choices` picks each step's node (greedy, sampling) and
  `service.inference.completion` finishes a rollout cut short by the deadline.
- `service.inference.scoring`: rollouts scored by mission time after the optimal trip order
  and direction (`row_mission_times`, the closed form of `service.core.trips.order_trips`).
- `service.inference.strategies`: the strategies, the best rollout per problem returned as
  trips in instance indices.

Anytime: `deadline` is an absolute `time.perf_counter()` time. A strategy stops before a
step that would cross it and returns the best complete rollout so far; when it has none,
it completes its most advanced partial rollout with the nearest feasible point
(`truncated: True`). Every step is vectorised over rollouts and nodes.
"""

from __future__ import annotations

from service.inference.choices import greedy_choice, sampling_choice
from service.inference.completion import complete_nearest, salvage
from service.inference.contract import NO_DEADLINE, DecodeContext, Decoded, DecodingError, DecodingStrategy
from service.inference.rollouts import Rollouts, Run, initial_state, run_rollouts
from service.inference.scoring import best_order_mission_time_s, row_mission_times, steps_to_trips
from service.inference.strategies import (
    SAMPLING_CHUNK_CELLS,
    BeamSearch,
    Greedy,
    Multistart,
    Sampling,
    strategy_for,
)

__all__ = [
    "NO_DEADLINE",
    "SAMPLING_CHUNK_CELLS",
    "BeamSearch",
    "DecodeContext",
    "Decoded",
    "DecodingError",
    "DecodingStrategy",
    "Greedy",
    "Multistart",
    "Rollouts",
    "Run",
    "Sampling",
    "best_order_mission_time_s",
    "complete_nearest",
    "greedy_choice",
    "initial_state",
    "row_mission_times",
    "run_rollouts",
    "salvage",
    "sampling_choice",
    "steps_to_trips",
    "strategy_for",
]
