"""Where a decode spends its CPU time: encoder, decoder calls, scoring, distances, the rest.

    .venv/bin/python -m service.inference.profiling [--repeats 5] [--cases greedy-100,sample1280-100]
        [--idle-ms 250]

Each case decodes a seeded uniform instance (n points in a square of half-width 5 km, base
at the centre; n = 1000 through `RoutingBatch.sectors(instance, 150)`) from a fresh
`DecodeContext` (one request: encoder, decoding, scoring, the feasibility check) on one
onnxruntime thread, and reports the median over the repeats of this process's CPU time
(`time.process_time`, the closer estimate of an idle machine's wall time on a shared one):

- encoder: `OnnxPolicy.encode` (once per request);
- decoder: every decoder step (`Stepper.run`), with the number of calls;
- distances: the batch's distance matrix (`RoutingBatch.distance_m`);
- scoring: `row_mission_times` and `Decoded.build` (trips, the evaluator's check);
- mask/state/Python: the rest (masks, moves, choices, the loop itself).

The timers wrap those functions (about 1 us per decoder call is the timers' own cost, counted
in the decoder column). `rows/ms`: complete rollouts per millisecond of the whole decode.
`--idle-ms` sleeps that long before each repeat, as between a service's sporadic requests
(the caches have cooled; back to back, they have not). Used for docs/decoding-profile.md.
"""

from __future__ import annotations

import argparse
import statistics
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from service.core.instance import Instance
from service.inference import contract, onnx_policy, problems, scoring
from service.inference.contract import DecodeContext
from service.inference.onnx_policy import OnnxPolicy
from service.inference.problems import RoutingBatch
from service.inference.strategies import BeamSearch, Greedy, Multistart, Sampling

MODEL_DIR = Path(__file__).resolve().parents[2] / "checkpoints" / "policy"
SECTOR_POINTS = 150

CASES = {
    "greedy-100": (Greedy(), 100),
    "greedy-200": (Greedy(), 200),
    "greedy-1000": (Greedy(), 1000),
    "sample1280-100": (Sampling(1280, seed=0), 100),
    "sample1280-200": (Sampling(1280, seed=0), 200),
    "sample128-1000": (Sampling(128, seed=0), 1000),
    "beam64-100": (BeamSearch(64), 100),
    "beam64-200": (BeamSearch(64), 200),
    "beam16-1000": (BeamSearch(16), 1000),
    "multistart-100": (Multistart(), 100),
    "multistart-200": (Multistart(), 200),
    "multistart1-1000": (Multistart(augment=False), 1000),
}


def uniform(n: int, seed: int = 0) -> Instance:
    """`tests.conftest.uniform_instance`: n uniform points within 5 km of the base."""
    rng = np.random.default_rng(seed)
    return Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (n, 2)))


def batch_of(instance: Instance) -> RoutingBatch:
    if instance.n_points <= 200:
        return RoutingBatch.whole(instance)
    return RoutingBatch.sectors(instance, SECTOR_POINTS)


@dataclass
class Timers:
    seconds: dict[str, float] = field(default_factory=dict)
    calls: dict[str, int] = field(default_factory=dict)

    def wrap(self, key: str, fn):
        clock = time.process_time

        def timed(*args, **kwargs):
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[key] = self.seconds.get(key, 0.0) + clock() - start
                self.calls[key] = self.calls.get(key, 0) + 1

        return timed


@contextmanager
def instrumented(timers: Timers):
    """Time the encoder, decoder steps, distances and scoring while inside (restored after)."""
    patches = [
        (onnx_policy.OnnxPolicy, "encode"),
        (onnx_policy.Stepper, "run"),
        (scoring, "row_mission_times"),
    ]
    saved = [(owner, name, owner.__dict__[name]) for owner, name in patches]
    names = {"encode": "encoder", "run": "decoder", "row_mission_times": "scoring"}
    build = contract.Decoded.__dict__["build"]
    distance = problems.RoutingBatch.__dict__["distance_m"]
    try:
        for owner, name, fn in saved:
            setattr(owner, name, timers.wrap(names[name], fn))
        contract.Decoded.build = classmethod(timers.wrap("scoring", build.__func__))
        timed_distance = cached_property(timers.wrap("distances", distance.func))
        timed_distance.__set_name__(problems.RoutingBatch, "distance_m")
        problems.RoutingBatch.distance_m = timed_distance
        yield
    finally:
        for owner, name, fn in saved:
            setattr(owner, name, fn)
        contract.Decoded.build = build
        problems.RoutingBatch.distance_m = distance


def profile_case(policy: OnnxPolicy, strategy, n: int, repeats: int, idle_s: float = 0.0) -> dict:
    instance = uniform(n)
    strategy.decode(DecodeContext(policy, batch_of(instance)))  # warm-up
    rows = []
    for _ in range(repeats):
        if idle_s > 0.0:
            time.sleep(idle_s)
        timers = Timers()
        with instrumented(timers):
            start = time.process_time()
            decoded = strategy.decode(DecodeContext(policy, batch_of(instance)))
            total = time.process_time() - start
        parts = {k: timers.seconds.get(k, 0.0) for k in ("encoder", "decoder", "distances", "scoring")}
        rows.append(
            {
                "total": total,
                **parts,
                "rest": total - sum(parts.values()),
                "calls": timers.calls.get("decoder", 0),
                "rollouts": decoded.rollouts,
            }
        )
    out = {key: statistics.median(r[key] for r in rows) for key in rows[0]}
    out["mission_time_s"] = decoded.mission_time_s
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument("--idle-ms", type=float, default=0.0, help="sleep before each repeat")
    args = parser.parse_args(argv)
    policy = OnnxPolicy.load(MODEL_DIR, threads=1)
    print(
        "| case | total ms | encoder | decoder (calls) | distances | scoring | mask/state/Python "
        "| rows/ms | mission s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.cases.split(","):
        strategy, n = CASES[name]
        r = profile_case(policy, strategy, n, args.repeats, args.idle_ms / 1000.0)
        ms = {k: 1000.0 * r[k] for k in ("total", "encoder", "decoder", "distances", "scoring", "rest")}
        print(
            f"| {name} | {ms['total']:.1f} | {ms['encoder']:.1f} | {ms['decoder']:.1f} ({r['calls']:.0f}) "
            f"| {ms['distances']:.2f} | {ms['scoring']:.2f} | {ms['rest']:.1f} "
            f"| {r['rollouts'] / ms['total']:.2f} | {r['mission_time_s']:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
