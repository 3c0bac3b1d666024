"""How good is the policy's first move from the base? A diagnostic table.

The single greedy rollout from the base is the rollout forced to start at the policy's
most likely first point. On the trainer's seeded validation set this prints, per size,
how sharp that first-step distribution is, where its choice ranks among all forced
starts (each rolled out greedily), and the greedy, best and mean forced-start lengths:

    python -m model_export.first_step checkpoints/policy/trainer_state.pt [other.pt ...]

A low rank with a sharp distribution means the first move is confidently wrong; a
greedy length near the mean over starts means greedy tracks the typical rollout, not
the best one that multistart serves. `--sampled` adds how well one sampled rollout per
start (what the "expected" first-step term learns from) ranks the starts: the mean rank
correlation between two sampled rollouts, and between a sampled and the greedy one.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from model_export.data import validation_set
from model_export.env import RoutingEnv
from model_export.rollout import PolicyRollout
from model_export.train import _tensor, policy_of_state


def rank_correlation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Spearman rank correlation of each row of a with the same row of b (B, N), no ties."""
    ra = np.argsort(np.argsort(a, axis=1), axis=1).astype(float)
    rb = np.argsort(np.argsort(b, axis=1), axis=1).astype(float)
    ra -= ra.mean(axis=1, keepdims=True)
    rb -= rb.mean(axis=1, keepdims=True)
    return (ra * rb).sum(axis=1) / np.sqrt((ra**2).sum(axis=1) * (rb**2).sum(axis=1))


@torch.no_grad()
def sampled_rank_correlations(
    policy, coords: torch.Tensor, range_norm: torch.Tensor
) -> dict[str, np.ndarray]:
    """Per instance: rank correlation over the starts of two sampled rollouts' lengths, and
    of a sampled with the greedy rollouts' lengths."""
    n = coords.shape[1] - 1
    starts = torch.arange(1, n + 1).repeat(len(coords), 1)
    rollout = PolicyRollout(policy)
    greedy, *_ = rollout(coords, range_norm, n, first_nodes=starts, greedy=True)
    one, *_ = rollout(coords, range_norm, n, first_nodes=starts)
    two, *_ = rollout(coords, range_norm, n, first_nodes=starts)
    return {
        "sampled_sampled": rank_correlation(one.numpy(), two.numpy()),
        "sampled_greedy": rank_correlation(one.numpy(), greedy.numpy()),
    }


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
    parser.add_argument("--sampled", action="store_true", help="add the sampled rollouts' rank correlations")
    args = parser.parse_args(argv)
    torch.manual_seed(args.seed)
    sizes = [int(s) for s in args.sizes.split(",")]
    batches = validation_set(args.seed, args.per_cell, sizes)
    extra = " sampled~sampled | sampled~greedy |" if args.sampled else ""
    print(
        "| checkpoint | n | entropy (nats) | p(chosen) | rank of chosen start | greedy / mean | best / mean |"
        + extra
    )
    print("|---|---|---|---|---|---|---|" + ("---|---|" if args.sampled else ""))
    for path in args.checkpoints:
        policy = policy_of_state(torch.load(path, map_location="cpu", weights_only=False))
        per_n: dict[int, list[dict]] = {}
        for batch in batches:
            coords, r = _tensor(batch, "cpu")
            figures = first_step_figures(policy, coords, r)
            if args.sampled:
                figures |= sampled_rank_correlations(policy, coords, r)
            per_n.setdefault(coords.shape[1] - 1, []).append(figures)
        for n, parts in sorted(per_n.items()):
            f = {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}
            print(
                f"| {path} | {n} | {f['entropy'].mean():.2f} of {np.log(n):.2f} | {f['p_chosen'].mean():.2f} "
                f"| {f['rank'].mean():.1f} of {n} | {np.mean(f['greedy'] / f['mean']):.3f} "
                f"| {np.mean(f['best'] / f['mean']):.3f} |"
                + (
                    f" {f['sampled_sampled'].mean():.2f} | {f['sampled_greedy'].mean():.2f} |"
                    if args.sampled
                    else ""
                )
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
