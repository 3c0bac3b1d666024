"""Imitation of local-search-improved routes (expert iteration, a cheap dense signal).

The teacher of an instance is the policy's own greedy route improved to a local optimum
by `service.solvers.local_search` (a few ms per instance). The policy then learns to
fly the teacher's trips: a teacher-forced rollout whose loss is the cross-entropy of
every decision. Inside a trip the target is the teacher's next point (or the base at
the trip's end). At the base any remaining trip may come next, flown either way (the
trainer's cost is distance, so order and direction do not change it): the target there
is the set of all ends of the remaining trips, -log sum_{a in set} p(a), and the rollout
continues with the end the policy itself likes best, so no arbitrary trip order is
imposed on it. The very first move from the base carries no loss: which trip to fly
first is the RL first-step term's to learn (model_export/train.py), and the set target
there would only spread the first move over every trip end.
"""

from __future__ import annotations

import numpy as np
import torch

from model_export.data import InstanceBatch, service_instances


def local_search_trips(batch: InstanceBatch, routes: np.ndarray) -> list[list[list[int]]]:
    """Each instance's route (node sequence from the base, trailing zeros allowed) improved
    by the service's local search to a local optimum; trips of node indices."""
    from service.core.trips import route_to_trips
    from service.solvers.local_search import local_search

    return [
        local_search(instance, route_to_trips([0, *map(int, route)]))
        for (instance, _), route in zip(service_instances(batch), routes)
    ]


class TripTeacher:
    """Which next nodes the teacher allows, step by step, for B instances (one rollout each).

    A teacher is abandoned for an instance (`active` False; its later steps carry no loss)
    when none of its allowed nodes is feasible under the environment's mask, which float32
    rounding can cause on a trip that uses its range to the micrometre."""

    def __init__(self, trips: list[list[list[int]]], n_nodes: int, device=None):
        self.n_nodes = n_nodes
        self.device = device
        self.remaining = [[list(t) for t in inst] for inst in trips]
        self.queue: list[list[int]] = [[] for _ in trips]
        self.in_trip = [False] * len(trips)
        self.active = torch.ones(len(trips), dtype=torch.bool, device=device)
        self.decisions = torch.zeros(len(trips), device=device)
        self.started = torch.zeros(len(trips), dtype=torch.bool, device=device)  # past the first move

    def allowed(self) -> torch.Tensor:
        """(B, 1, N+1) bool: the teacher's next node, or every end of a remaining trip."""
        rows, nodes = [], []
        for b, queue in enumerate(self.queue):
            if self.in_trip[b]:
                rows.append(b)
                nodes.append(queue[0] if queue else 0)
            else:
                for trip in self.remaining[b]:
                    rows += [b, b]
                    nodes += [trip[0], trip[-1]]
        out = torch.zeros(len(self.queue), 1, self.n_nodes, dtype=torch.bool)
        out[rows, 0, nodes] = True
        return out.to(self.device)

    def advance(self, selected: torch.Tensor) -> None:
        """Follow the chosen nodes (B, 1): a trip end at the base opens that trip."""
        for b, (node, active) in enumerate(zip(selected[:, 0].tolist(), self.active.tolist())):
            if not active:
                continue
            if not self.in_trip[b]:
                if node == 0:
                    continue
                trip = next(t for t in self.remaining[b] if node in (t[0], t[-1]))
                self.remaining[b].remove(trip)
                self.queue[b] = (trip if trip[0] == node else trip[::-1])[1:]
                self.in_trip[b] = True
            elif node == 0:
                self.in_trip[b] = False
            else:
                self.queue[b].pop(0)


def teacher_step(
    logp: torch.Tensor, mask: torch.Tensor, finished: torch.Tensor, teacher: TripTeacher
) -> tuple[torch.Tensor, torch.Tensor]:
    """One teacher-forced decision: (selected (B, 1), log-prob of the allowed set (B, 1)).

    The rollout follows the allowed node the policy likes best; where the teacher is
    abandoned it follows the policy's greedy choice. Those steps and the first move carry
    no loss."""
    allowed = teacher.allowed() & mask
    teacher.active &= allowed[:, 0].any(dim=-1) | finished[:, 0]
    following = teacher.active[:, None] & ~finished
    choice = torch.where(following.unsqueeze(-1), allowed, mask)
    selected = logp.detach().masked_fill(~choice, float("-inf")).argmax(dim=-1)
    set_logp = torch.logsumexp(logp.masked_fill(~choice, float("-inf")), dim=-1)  # never all -inf
    scored = following & teacher.started[:, None]
    teacher.decisions += scored[:, 0].float()
    teacher.advance(selected)
    teacher.started[:] = True
    return selected, torch.where(scored, set_logp, torch.zeros_like(set_logp))
