"""What a caller asks of a plan, independent of how it arrived (HTTP, CLI, benchmarks)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Decoding = Literal["auto", "greedy", "sample", "beam", "multistart"]
DECODINGS: tuple[str, ...] = ("auto", "greedy", "sample", "beam", "multistart")


@dataclass(frozen=True)
class PlanOptions:
    """`decoding` "auto" lets the planner choose; an explicit strategy runs alone, with its width.

    `refine`: None lets auto decide (it refines), True/False forces it; explicit strategies
    refine only when it is True. `seed` seeds sampling and refinement. `incumbent` is the route
    the UAV flies now (re-planning): the answer is never worse than it, repaired.
    """

    decoding: Decoding = "auto"
    samples: int | None = None
    beam_width: int | None = None
    augment: bool | None = None
    seed: int = 0
    refine: bool | None = None
    incumbent: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.decoding not in DECODINGS:
            raise ValueError(f"decoding must be one of {', '.join(DECODINGS)}, got {self.decoding!r}")
