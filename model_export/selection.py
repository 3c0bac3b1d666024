"""Choose between trainer checkpoints by one held-out rule, fixed before measuring.

A checkpoint's score is the mean of two held-out scores, each the mean of its greedy and
multistart (every first point) gaps to Clarke-Wright, in %:

- `trainer`: the trainer's distribution (layouts, base placements, trip ranges from "many
  short trips" to "nearly one tour"), seed 4242, n = 20/50/100/150;
- `map`: the benchmark's map, a `MAP_SIDE_M` = 7 km square flown by the default UAV
  (R = 20.19 km, so r = 2.88 / s with s the farthest point in sides: mostly 2-6.5,
  2.05-8.27 over the set), seed 4343, n = 20/50/100/150/200, the sizes at which the
  benchmark compares the policy.

Each set has 8 instances per size x layout x base placement (`--per-cell`; how the rule
came to be: benchmarks/results/policy_selection/README.md). No training run validates on
either seed, so neither was selected on. The lowest score wins; ties keep the first
checkpoint (the incumbent):

    uav-route select checkpoints/policy/trainer_state.pt candidates/x/trainer_state.pt

`--record-in checkpoints/policy/manifest.json` stores the first checkpoint's figures on both
sets (and each set's span of normalised trip ranges R/s) under the manifest's `held_out`
key, after checking that its weights are the ones exported beside the manifest: `auto`
reads them to decide whether the policy's start is worth decoding for a request
(`OnnxPolicy.start_gap`).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from model_export.rollout import PolicyRollout
from model_export.train import policy_of_state, reference_set, validation_gaps, validation_score
from service.core.uav import UavParams

CPU = torch.device("cpu")

# The side of the benchmark's square map (benchmarks/instances.py `SIDE_M`, which the trainer
# does not import; tests/test_selection.py holds the two equal). The `map` set draws its
# trip ranges as the default UAV's R in sides of this map, so that its normalised ranges
# R/s are the benchmark's.
MAP_SIDE_M = 7000.0


@dataclass(frozen=True)
class HeldOutSet:
    """A seeded held-out set of the rule: its sizes and, for a fixed map, the trip range in
    map sides."""

    name: str
    seed: int
    sizes: tuple[int, ...]
    range_sides: float | None = None  # None: trip ranges drawn as in training


RULE = (
    HeldOutSet("trainer", 4242, (20, 50, 100, 150)),
    HeldOutSet("map", 4343, (20, 50, 100, 150, 200), UavParams().max_trip_distance_m / MAP_SIDE_M),
)


def held_out_figures(
    states: list[dict], held_out: HeldOutSet, per_cell: int
) -> tuple[list[dict[str, float]], tuple[float, float]]:
    """`validation_gaps` of every checkpoint on one held-out set (the same instances for all),
    and the smallest and largest normalised trip range R/s among its instances (the span
    its figures speak for)."""
    batches, cw = reference_set(held_out.seed, per_cell, held_out.sizes, held_out.range_sides)
    figures = [
        validation_gaps(PolicyRollout(policy_of_state(s)), batches, cw, held_out.sizes, CPU) for s in states
    ]
    ranges = np.concatenate([b.range_norm for b in batches])
    return figures, (float(ranges.min()), float(ranges.max()))


def exported_weights_match(state: dict, model_dir: Path) -> bool:
    """Whether a trainer checkpoint's policy weights are those of `model_dir/policy.pt`."""
    exported = torch.load(model_dir / "policy.pt", map_location="cpu", weights_only=False)["policy"]
    mine = state["policy"]
    return exported.keys() == mine.keys() and all(torch.equal(exported[k], mine[k]) for k in mine)


def record_held_out(
    manifest_path: Path,
    results: list[tuple[HeldOutSet, dict[str, float], tuple[float, float]]],
    per_cell: int,
    command: str,
) -> None:
    """Store one checkpoint's figures (and each set's R/s span) under the manifest's `held_out`."""
    manifest = json.loads(manifest_path.read_text())
    sets = []
    for held_out, figures, (low, high) in results:
        sets.append(
            {
                "name": held_out.name,
                "seed": held_out.seed,
                "sizes": list(held_out.sizes),
                "per_cell": per_cell,
                "range_sides": held_out.range_sides,
                "range_norm_min": round(low, 4),
                "range_norm_max": round(high, 4),
                "score": round(validation_score(figures), 4),
                "figures": {k: round(float(v), 4) for k, v in figures.items()},
            }
        )
    manifest["held_out"] = {
        "rule": "model_export/selection.py (RULE): gaps to Clarke-Wright in %, greedy and multistart (every first point)",
        "command": command,
        # the exported files these figures belong to: the server ignores them for other files
        "files_sha256": {name: entry["sha256"] for name, entry in manifest["files"].items()},
        "score": round(float(np.mean([s["score"] for s in sets])), 4),
        "sets": sets,
    }
    manifest_path.write_text(json.dumps(manifest, indent=2) + "\n")


def figure_table(names: list[str], figures: list[dict[str, float]], sizes) -> list[str]:
    """Markdown rows: greedy and multistart gap per size, and the set's score."""
    header = [f"greedy n{n}" for n in sizes] + [f"multi n{n}" for n in sizes]
    rows = ["| checkpoint | " + " | ".join(header) + " | score |", "|---" + "|---:" * (len(header) + 1) + "|"]
    for name, figs in zip(names, figures):
        cells = [figs[f"greedy_gap_n{n}"] for n in sizes] + [figs[f"multistart_gap_n{n}"] for n in sizes]
        rows.append(
            f"| {name} | " + " | ".join(f"{c:+.2f}" for c in cells) + f" | {validation_score(figs):.3f} |"
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="uav-route select", description=__doc__.splitlines()[0])
    parser.add_argument(
        "checkpoints", nargs="+", help="trainer checkpoints (.pt); the first is the incumbent"
    )
    parser.add_argument("--per-cell", type=int, default=8, help="instances per size x layout x base cell")
    parser.add_argument(
        "--sizes", help="comma-separated sizes for both sets instead of the rule's (quick looks)"
    )
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument(
        "--record-in",
        help="a policy manifest.json: store the first checkpoint's figures there (its weights must be the exported ones)",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    states = [torch.load(p, map_location="cpu", weights_only=False) for p in args.checkpoints]
    manifest_path = Path(args.record_in) if args.record_in else None
    if manifest_path is not None and not exported_weights_match(states[0], manifest_path.parent):
        parser.error(
            f"{args.checkpoints[0]}'s policy weights are not those of {manifest_path.parent / 'policy.pt'}"
        )
    first_figures = []
    scores = np.zeros((len(RULE), len(states)))
    for i, held_out in enumerate(RULE):
        if args.sizes:
            held_out = replace(held_out, sizes=tuple(int(n) for n in args.sizes.split(",")))
        figures, span = held_out_figures(states, held_out, args.per_cell)
        scores[i] = [validation_score(f) for f in figures]
        first_figures.append((held_out, figures[0], span))
        print(f"\nheld-out set `{held_out.name}` (seed {held_out.seed}), gap to Clarke-Wright %:")
        print("\n".join(figure_table(args.checkpoints, figures, held_out.sizes)), flush=True)
    total = scores.mean(axis=0)
    print("\n| checkpoint | " + " | ".join(h.name for h in RULE) + " | score |")
    print("|---" + "|---:" * (len(RULE) + 1) + "|")
    for path, column, score in zip(args.checkpoints, scores.T, total):
        print(f"| {path} | " + " | ".join(f"{s:.3f}" for s in column) + f" | {score:.3f} |")
    print(f"\nchosen: {args.checkpoints[int(np.argmin(total))]}")
    if manifest_path is not None:
        command = "uav-route select " + " ".join(sys.argv[1:] if argv is None else argv)
        record_held_out(manifest_path, first_figures, args.per_cell, command)
        print(f"recorded {args.checkpoints[0]}'s held-out figures in {manifest_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
