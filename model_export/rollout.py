"""Policy rollouts in the torch environment (training and validation)."""

from __future__ import annotations

import torch
from torch import nn

from model_export.env import RoutingEnv
from model_export.imitation import TripTeacher, teacher_step
from model_export.model import AttentionPolicy


class PolicyRollout(nn.Module):
    """forward() runs whole rollouts, so DistributedDataParallel can wrap it."""

    def __init__(self, policy: AttentionPolicy):
        super().__init__()
        self.policy = policy

    def forward(
        self,
        coords: torch.Tensor,
        range_norm: torch.Tensor,
        rollouts: int,
        first_nodes: torch.Tensor | None = None,
        greedy: bool = False,
        return_actions: bool = False,
        teacher: TripTeacher | None = None,
    ):
        """Lengths (B, R), summed log-probs (B, R), first-step log-probs (B, N+1) or None, actions.

        With a `teacher` (one rollout per instance) the rollout is teacher-forced and the
        summed log-probs are those of the teacher's allowed sets (model_export/imitation.py)."""
        enc = self.policy.encoder(coords, range_norm)
        env = RoutingEnv(coords, range_norm, rollouts)
        first_logp = None
        actions = []
        if first_nodes is not None:
            first_logp = self.policy.decoder(
                *enc, range_norm, env.current[:, :1], env.remaining[:, :1], env.mask()[:, :1]
            )[:, 0]
            env.step(first_nodes)
            actions.append(first_nodes)
        logp_sum = torch.zeros_like(env.length)
        while not env.all_finished():
            mask = env.mask()
            logp = self.policy.decoder(*enc, range_norm, env.current, env.remaining, mask)
            if teacher is not None:
                selected, step_logp = teacher_step(logp, mask, env.finished, teacher)
            else:
                if greedy:
                    selected = logp.argmax(dim=-1)
                else:
                    flat = logp.detach().exp().reshape(-1, logp.shape[-1])
                    selected = torch.multinomial(flat, 1).reshape(logp.shape[:-1])
                step_logp = logp.gather(-1, selected.unsqueeze(-1)).squeeze(-1)
                step_logp = torch.where(env.finished, torch.zeros_like(step_logp), step_logp)
            logp_sum = logp_sum + step_logp
            env.step(selected)
            if return_actions:
                actions.append(selected)
        return env.length, logp_sum, first_logp, (torch.stack(actions, dim=-1) if return_actions else None)
