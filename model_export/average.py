"""Average the policy weights of several trainer checkpoints (the last epochs of a run).

At a low learning rate the epoch-to-epoch weights scatter around a minimum; their mean
is usually a better policy than any one of them and less of a lucky draw on the
validation set than "the best epoch". The result is a trainer checkpoint: the latest
input's state (optimiser, schedule position, RNG, history) with the averaged weights and
one more history row, their validation on the run's fixed set (`phase_n` says which
epochs were averaged), so `uav-route export` records the averaged policy's own figures.

`--holdout-seed` also validates every input and the average on a second seeded set that
no epoch was selected on, for an honest choice between them:

    uav-route average runs/r/snap_epoch4*.pt --out runs/r/averaged.pt --holdout-seed 7
"""

from __future__ import annotations

import copy

import torch

from model_export.rollout import PolicyRollout
from model_export.selection import HeldOutSet, figure_table, held_out_figures
from model_export.train import TrainConfig, policy_of_state, reference_set, validation_gaps

CPU = torch.device("cpu")


def average_weights(states: list[dict]) -> dict[str, torch.Tensor]:
    """Element-wise mean of the `policy` state dicts (float tensors; others from the first)."""
    first = states[0]["policy"]
    averaged = {}
    for name, tensor in first.items():
        if torch.is_floating_point(tensor):
            averaged[name] = (
                torch.stack([s["policy"][name].float() for s in states]).mean(dim=0).to(tensor.dtype)
            )
        else:
            averaged[name] = tensor.clone()
    return averaged


def averaged_checkpoint(states: list[dict]) -> dict:
    """The latest state with the averaged weights and its validation row appended."""
    states = sorted(states, key=lambda s: s["step"])
    latest = copy.copy(states[-1])
    latest["policy"] = average_weights(states)
    cfg = TrainConfig.from_dict(latest["config"])
    batches, cw = reference_set(cfg.val_seed, cfg.val_per_cell, cfg.val_sizes)
    figures = validation_gaps(PolicyRollout(policy_of_state(latest)), batches, cw, cfg.val_sizes, CPU)
    epochs = [s["epoch"] for s in states]
    row = dict(latest["history"][-1]) if latest.get("history") else {}
    row.update({"phase_n": f"mean of epochs {'/'.join(map(str, epochs))}"})
    row.update({k: round(v, 3) for k, v in figures.items()})
    latest["history"] = [*latest.get("history", []), row]
    latest["averaged_epochs"] = epochs
    return latest


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="uav-route average", description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", help="trainer checkpoints (.pt) of one run")
    parser.add_argument("--out", required=True, help="the averaged trainer checkpoint (.pt)")
    parser.add_argument("--holdout-seed", type=int, help="also compare inputs and average on this seeded set")
    parser.add_argument(
        "--compare", nargs="*", default=[], help="more checkpoints for the held-out table only"
    )
    parser.add_argument(
        "--holdout-sizes", help="comma-separated sizes of the held-out set (default: the run's)"
    )
    parser.add_argument("--holdout-per-cell", type=int, help="instances per size x layout x base cell")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    states = [torch.load(p, map_location="cpu", weights_only=False) for p in args.checkpoints]
    configs = {repr(s["config"]["policy"]) for s in states}
    if len(configs) != 1:
        parser.error("the checkpoints have different policy configs")
    averaged = averaged_checkpoint(states)
    torch.save(averaged, args.out)
    print(f"{args.out}: mean of epochs {averaged['averaged_epochs']}; validation {averaged['history'][-1]}")
    if args.holdout_seed is not None:
        cfg = TrainConfig.from_dict(averaged["config"])
        sizes = tuple(int(n) for n in args.holdout_sizes.split(",")) if args.holdout_sizes else cfg.val_sizes
        others = [(p, torch.load(p, map_location="cpu", weights_only=False)) for p in args.compare]
        named = [*zip(args.checkpoints, states), *others, (args.out, averaged)]
        held_out = HeldOutSet(f"seed {args.holdout_seed}", args.holdout_seed, sizes)
        per_cell = args.holdout_per_cell or cfg.val_per_cell
        figures, _ = held_out_figures([s for _, s in named], held_out, per_cell)
        print(f"held-out set (seed {args.holdout_seed}), gap to Clarke-Wright %:")
        names = [f"{path} (epoch {state['epoch']})" for path, state in named]
        print("\n".join(figure_table(names, figures, sizes)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
