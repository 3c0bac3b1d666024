"""How good is the policy's first move from the base? A diagnostic table.

The single greedy rollout from the base is the rollout forced to start at the policy's
most likely first point. On the trainer's seeded validation set this prints, per size,
how sharp that first-step distribution is, where its choice ranks among all forced
starts (each rolled out greedily), and the greedy, best and mean forced-start lengths:

    python -m model_export.first_step checkpoints/policy/trainer_state.pt [other.pt ...]

A low rank with a sharp distribution means the first move is confidently wrong; a
greedy length near the mean over starts means greedy tracks the typical rollout, not
the best one that multistart serves.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from model_export.average import policy_of_state
from model_export.data import validation_set
from model_export.env import RoutingEnv
from model_export.rollout import PolicyRollout
from model_export.train import _tensor


def start_ranks(start_lengths: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """Rank (1 = shortest) of each instance's chosen start among its starts' lengths (B, N);
    `chosen` holds 0-based start indices (B,)."""
    mine = start_lengths[np.arange(len(chosen)), chosen]
    return (start_lengths < mine[:, None]).sum(axis=1) + 1


@torch.no_grad()
def first_step_figures(policy, coords: torch.Tensor, range_norm: torch.Tensor) -> dict[str, np.ndarray]:
    """Per instance: first-step entropy (nats), probability of the chosen first point,
    its rank, and greedy / best / mean forced-start lengths."""
    n = coords.shape[1] - 1
    enc = policy.encoder(coords, range_norm)
    env = RoutingEnv(coords, range_norm, 1)
    logp = policy.decoder(*enc, range_norm, env.current, env.remaining, env.mask())[:, 0, 1:]
    p = logp.exp()
    starts = torch.arange(1, n + 1).repeat(len(coords), 1)
    lengths, *_ = PolicyRollout(policy)(coords, range_norm, n, first_nodes=starts, greedy=True)
    lengths = lengths.numpy()
    chosen = logp.argmax(dim=-1).numpy()
    return {
        "entropy": (-(p * logp).sum(dim=-1)).numpy(),
        "p_chosen": p.max(dim=-1).values.numpy(),
        "rank": start_ranks(lengths, chosen),
        "greedy": lengths[np.arange(len(chosen)), chosen],
        "best": lengths.min(axis=1),
        "mean": lengths.mean(axis=1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m model_export.first_step", description=__doc__.splitlines()[0]
    )
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--seed", type=int, default=20261213, help="validation set seed (the trainer's)")
    parser.add_argument("--per-cell", type=int, default=8)
    parser.add_argument("--sizes", default="20,50,100")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    batches = validation_set(args.seed, args.per_cell, sizes)
    print(
        "| checkpoint | n | entropy (nats) | p(chosen) | rank of chosen start | greedy / mean | best / mean |"
    )
    print("|---|---|---|---|---|---|---|")
    for path in args.checkpoints:
        policy = policy_of_state(torch.load(path, map_location="cpu", weights_only=False))
        per_n: dict[int, list[dict]] = {}
        for batch in batches:
            coords, r = _tensor(batch, "cpu")
            per_n.setdefault(coords.shape[1] - 1, []).append(first_step_figures(policy, coords, r))
        for n, parts in sorted(per_n.items()):
            f = {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}
            print(
                f"| {path} | {n} | {f['entropy'].mean():.2f} of {np.log(n):.2f} | {f['p_chosen'].mean():.2f} "
                f"| {f['rank'].mean():.1f} of {n} | {np.mean(f['greedy'] / f['mean']):.3f} "
                f"| {np.mean(f['best'] / f['mean']):.3f} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
