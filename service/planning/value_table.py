"""The decoding-value table: what each way of starting a plan is worth, measured on held-out
instances, that `auto` chooses by.

A *choice* is one way `auto` can start: `classical` (Clarke-Wright), or one policy decoding
(`CHOICES`: greedy, multistart with and without the 8 symmetric transforms, sampling and beam
search at two widths each) with Clarke-Wright's start as a second candidate, the better of the
two then refined to the deadline. `uav-route bench --suite value --record-in <manifest>`
(benchmarks/decoding_value.py) runs every choice through `auto`'s own path on held-out
instances per size band and range band and stores, under the manifest's `decoding_value` key:

- per choice, the start alone: its median wall time (ms) and mean gap (%);
- per choice and total budget (`budgets_ms`), the mean gap of the refined answer, null where
  the cost model said the choice does not fit that budget;

each gap being mission time / the best found for that instance by any choice at any budget
- 1; and per policy choice, the standard error of its lead over `classical` (the per-instance
differences of the two gaps on the same instances), for the start and each budget. A policy
choice is picked only when its mean lead over `classical` exceeds that standard error
(`ValueTable.pick`): the table is measured on a few instances per band, and a pick inside its
own noise spends decoding time the refinement then lacks. The table counts only with the
sha256 of the ONNX files it was measured on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from service.inference.decoding import BeamSearch, Greedy, Multistart, Sampling

CLASSICAL = "classical"


_STRATEGIES: dict[str, Any] = {  # the policy decoding of each choice, given the seed
    "greedy": lambda seed: Greedy(),
    "multistart": lambda seed: Multistart(augment=False),
    "multistart-x8": lambda seed: Multistart(augment=True),
    "sampling-64": lambda seed: Sampling(samples=64, seed=seed),
    "sampling-256": lambda seed: Sampling(samples=256, seed=seed),
    "beam-4": lambda seed: BeamSearch(beam_width=4),
    "beam-16": lambda seed: BeamSearch(beam_width=16),
}
CHOICES: tuple[str, ...] = (CLASSICAL, *_STRATEGIES)


def choice_strategy(choice: str, seed: int = 0):
    """The policy decoding of `choice` (None for `classical`); ValueError for an unknown name."""
    if choice == CLASSICAL:
        return None
    if choice not in _STRATEGIES:
        raise ValueError(f"unknown decoding choice {choice!r}; choose from {', '.join(CHOICES)}")
    return _STRATEGIES[choice](seed)


@dataclass(frozen=True)
class ChoiceValue:
    """One choice's measured figures in one band."""

    start_ms: float | None  # median wall time of the start alone
    start_gap_pct: float | None  # mean gap of the start alone (no refinement)
    refined_gap_pct: tuple[float | None, ...]  # mean gap refined, at the table's budgets_ms
    # the standard error (%) of the lead over `classical` of the start alone and refined at each
    # budget (None: not measured; 0 for `classical` itself and in tables recorded without it)
    start_lead_se_pct: float | None = None
    refined_lead_se_pct: tuple[float | None, ...] = ()

    def lead_se_pct(self, at: int | None) -> float:
        """The standard error of the lead at budget index `at` (None: the start alone)."""
        if at is None:
            se = self.start_lead_se_pct
        else:
            se = self.refined_lead_se_pct[at] if at < len(self.refined_lead_se_pct) else None
        return 0.0 if se is None else se


@dataclass(frozen=True)
class Band:
    """One size (its measured n) of a named range band (its instances' R/s span at that size)."""

    n: int
    range_norm_min: float
    range_norm_max: float
    instances: int
    choices: dict[str, ChoiceValue]
    range_band: str = ""

    @property
    def label(self) -> str:
        name = f"{self.range_band} trips, " if self.range_band else ""
        return f"{name}n = {self.n}, R/s {self.range_norm_min:.2f}-{self.range_norm_max:.2f}"


@dataclass(frozen=True)
class Expected:
    """A choice's expected gap (%) for a request, and the figure it was read from."""

    choice: str
    gap_pct: float
    at: str  # "start" or "<budget> ms"
    lead_se_pct: float = 0.0  # the standard error of its lead over `classical` there


@dataclass(frozen=True)
class ValueTable:
    budgets_ms: tuple[float, ...]
    bands: tuple[Band, ...]

    @classmethod
    def from_manifest(cls, manifest: dict[str, Any]) -> ValueTable | None:
        """The manifest's `decoding_value` table, or None when absent or measured on other files."""
        recorded = manifest.get("decoding_value") or {}
        files = manifest.get("files") or {}
        measured_on = recorded.get("files_sha256") or {}
        if not measured_on or any(
            (files.get(name) or {}).get("sha256") != h for name, h in measured_on.items()
        ):
            return None
        return cls.from_entry(recorded)

    @classmethod
    def from_entry(cls, recorded: dict[str, Any]) -> ValueTable | None:
        """The table of a `decoding_value` entry (whatever files it was measured on), or None
        when it holds no budgets or bands."""
        budgets = tuple(float(b) for b in recorded.get("budgets_ms", ()))
        bands = []
        for entry in recorded.get("bands", ()):
            choices = {
                name: ChoiceValue(
                    figures.get("start_ms"),
                    figures.get("start_gap_pct"),
                    tuple(figures.get("refined_gap_pct") or (None,) * len(budgets)),
                    figures.get("start_lead_se_pct"),
                    tuple(figures.get("refined_lead_se_pct") or ()),
                )
                for name, figures in entry["choices"].items()
                if name in CHOICES
            }
            bands.append(
                Band(
                    int(entry["n"]),
                    float(entry["range_norm_min"]),
                    float(entry["range_norm_max"]),
                    int(entry["instances"]),
                    choices,
                    str(entry.get("band", "")),
                )
            )
        if not budgets or not bands:
            return None
        return cls(budgets, tuple(bands))

    def band_for(self, n_points: int, range_norm: float) -> Band:
        """The band nearest the request: first the range band whose R/s span (over all its
        sizes) is nearest R/s (0 inside it, else the distance in log R/s; the first listed on
        a tie), then its size nearest n in log n."""
        groups: dict[str, list[Band]] = {}
        for band in self.bands:
            groups.setdefault(band.range_band, []).append(band)
        r = math.log(max(range_norm, 1e-9))

        def span_distance(bands: list[Band]) -> float:
            lo = math.log(min(b.range_norm_min for b in bands))
            hi = math.log(max(b.range_norm_max for b in bands))
            return max(lo - r, 0.0, r - hi)

        nearest = min(groups.values(), key=span_distance)
        return min(nearest, key=lambda b: abs(math.log(b.n) - math.log(max(n_points, 1))))

    def expected(self, band: Band, choice: str, budget_ms: float, refine: bool) -> Expected | None:
        """The choice's expected gap: the start's when not refined; else the refined gap at the
        largest measured budget not above `budget_ms` (the smallest when all are above it)."""
        value = band.choices.get(choice)
        if value is None:
            return None
        if not refine:
            if value.start_gap_pct is None:
                return None
            return Expected(choice, value.start_gap_pct, "start", value.lead_se_pct(None))
        at = max((i for i, b in enumerate(self.budgets_ms) if b <= budget_ms), default=0)
        gap = value.refined_gap_pct[at] if at < len(value.refined_gap_pct) else None
        if gap is None:
            return None
        return Expected(choice, gap, f"{self.budgets_ms[at]:g} ms", value.lead_se_pct(at))


def pick(fitting: list[Expected]) -> tuple[Expected, list[Expected]]:
    """The choice `auto` runs among `fitting` (expected gaps of the choices that fit, in CHOICES
    order), and the policy choices passed over for a lead over `classical` within its standard
    error. When `classical` is among them, a policy choice is eligible only when `classical`'s
    gap exceeds its own by more than its `lead_se_pct`; the lowest gap of the eligible choices
    and `classical` wins (ties: the earlier in CHOICES)."""
    classical = next((e for e in fitting if e.choice == CLASSICAL), None)
    if classical is None:
        return min(fitting, key=lambda e: e.gap_pct), []
    eligible, within_noise = [], []
    for e in fitting:
        if e.choice == CLASSICAL or classical.gap_pct - e.gap_pct > e.lead_se_pct:
            eligible.append(e)
        elif e.gap_pct < classical.gap_pct:
            within_noise.append(e)
    best = min(eligible, key=lambda e: e.gap_pct)
    return best, [e for e in within_noise if e.gap_pct < best.gap_pct]
