"""Shared by the trainer tests: a tiny policy and a few-step training config."""

from pathlib import Path

from model_export.model import PolicyConfig
from model_export.train import Phase, TrainConfig

SMALL = PolicyConfig(embed_dim=32, n_heads=4, n_layers=1, ff_dim=64)


def tiny_config(run_dir: Path, **kw) -> TrainConfig:
    return TrainConfig(
        run_dir=str(run_dir),
        phases=[Phase(6, 10, 10.0)],
        rollout_budget=40,
        steps_per_epoch=2,
        max_steps=4,
        val_per_cell=1,
        val_sizes=(8,),
        policy=SMALL,
        **kw,
    )
