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

Two teacher sources (the training setting `teacher`): `local_search`, the policy's own greedy
route on fresh random instances improved by our local search (`local_search_trips`); and
`labels`, instances and PyVRP routes of a strong-teacher label set (`uav-route label`,
model_export/label.py) drawn by `LabelPool`, each under one of the 8 dihedral symmetries of
the base-centred frame (a symmetry moves the points, not the trips). The targets are the
same either way: the teacher's trips, the set of remaining trip ends at the base.
"""

from __future__ import annotations

import json
from pathlib import Path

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


TEACHERS = ("local_search", "labels", "dagger")


class LabelPool:
    """The labelled instances of a label set, by size, for the `labels` teacher.

    `refresh` reads the set's manifest again and loads every shard not loaded yet (sha256
    checked against the manifest), so a pool follows a label job that is still writing;
    a manifest caught mid-write or a shard that does not match is left for the next
    refresh. `draw` returns one batch of a single size."""

    def __init__(self, directory: str | Path, symmetries: int = 8):
        if not 1 <= symmetries <= 8:
            raise ValueError(f"symmetries {symmetries!r}: 1 to 8")
        self.directory = Path(directory)
        self.symmetries = symmetries
        self.files: list[str] = []
        self.by_n: dict[int, list[tuple[np.ndarray, float, list[list[int]]]]] = {}
        self.refresh()
        if not len(self):
            raise ValueError(f"{self.directory}: no labelled instances")

    def __len__(self) -> int:
        return sum(len(group) for group in self.by_n.values())

    def refresh(self) -> int:
        """Load the shards the manifest lists and the pool lacks; how many were loaded."""
        from model_export.label import MANIFEST, _sha256
        from service.core.trips import route_to_trips

        try:
            shards = json.loads((self.directory / MANIFEST).read_text())["shards"]
        except (OSError, ValueError, KeyError):
            return 0
        loaded = 0
        for name, entry in sorted(shards.items()):
            path = self.directory / name
            if name in self.files or not path.exists() or _sha256(path) != entry.get("sha256"):
                continue
            with np.load(path) as z:
                co, ro = z["coord_offsets"], z["route_offsets"]
                coords, routes, ranges = z["coords"], z["routes"], z["range_norm"]
            for i in range(len(ranges)):
                xy = coords[co[i] : co[i + 1]]
                trips = route_to_trips(routes[ro[i] : ro[i + 1]].tolist())
                self.by_n.setdefault(len(xy) - 1, []).append((xy, float(ranges[i]), trips))
            self.files.append(name)
            loaded += 1
        return loaded

    def draw(self, rng: np.random.Generator, batch: int) -> tuple[InstanceBatch, list[list[list[int]]]]:
        """Up to `batch` labelled instances of one size and their trips: the size is that of a
        label drawn uniformly from the pool; `batch` distinct instances of it, each under a
        random symmetry, or, when the size has fewer, distinct (instance, symmetry) pairs."""
        from service.core.features import symmetric_transforms

        sizes = sorted(self.by_n)
        counts = np.array([len(self.by_n[n]) for n in sizes], dtype=float)
        group = self.by_n[sizes[int(rng.choice(len(sizes), p=counts / counts.sum()))]]
        if len(group) >= batch:
            picks = [
                (int(i), int(rng.integers(self.symmetries))) for i in rng.permutation(len(group))[:batch]
            ]
        else:
            pairs = [(i, s) for i in range(len(group)) for s in range(self.symmetries)]
            picks = [pairs[int(j)] for j in rng.permutation(len(pairs))[:batch]]
        coords = np.stack([symmetric_transforms(group[i][0], self.symmetries)[s] for i, s in picks])
        ranges = np.array([group[i][1] for i, _ in picks])
        trips = [[list(t) for t in group[i][2]] for i, _ in picks]
        return InstanceBatch(coords=coords, range_norm=ranges), trips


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
        self.forced: list[list[int]] = [[] for _ in trips]  # decisions followed first, unscored
        self.active = torch.ones(len(trips), dtype=torch.bool, device=device)
        self.decisions = torch.zeros(len(trips), device=device)
        self.started = torch.zeros(len(trips), dtype=torch.bool, device=device)  # past the first move

    @classmethod
    def after_prefix(cls, labels, n_nodes: int, device=None) -> TripTeacher:
        """A teacher that first forces each label's prefix (the policy's own decisions, no loss),
        then follows its continuation of the current trip and its other trips
        (`model_export.dagger.DaggerLabel`); a None label is abandoned from the start."""
        teacher = cls([label.trips if label else [] for label in labels], n_nodes, device)
        for b, label in enumerate(labels):
            if label is None:
                teacher.active[b] = False
                continue
            teacher.forced[b] = list(label.prefix)
            teacher.queue[b] = list(label.continuation)
            teacher.in_trip[b] = bool(label.prefix) and label.prefix[-1] != 0
        return teacher

    def forcing(self) -> torch.Tensor:
        """(B,) bool: which instances are still in their forced prefix."""
        return torch.tensor([bool(f) for f in self.forced], dtype=torch.bool, device=self.device)

    def allowed(self) -> torch.Tensor:
        """(B, 1, N+1) bool: the forced or the teacher's next node, or every end of a remaining
        trip."""
        rows, nodes = [], []
        for b, queue in enumerate(self.queue):
            if self.forced[b]:
                rows.append(b)
                nodes.append(self.forced[b][0])
            elif self.in_trip[b]:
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
            if self.forced[b]:
                self.forced[b].pop(0)
            elif not self.in_trip[b]:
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
    abandoned it follows the policy's greedy choice. Those steps, the first move and a
    forced prefix carry no loss."""
    allowed = teacher.allowed() & mask
    teacher.active &= allowed[:, 0].any(dim=-1) | finished[:, 0]
    following = teacher.active[:, None] & ~finished
    choice = torch.where(following.unsqueeze(-1), allowed, mask)
    selected = logp.detach().masked_fill(~choice, float("-inf")).argmax(dim=-1)
    set_logp = torch.logsumexp(logp.masked_fill(~choice, float("-inf")), dim=-1)  # never all -inf
    scored = following & teacher.started[:, None] & ~teacher.forcing()[:, None]
    teacher.decisions += scored[:, 0].float()
    teacher.advance(selected)
    teacher.started[:] = True
    return selected, torch.where(scored, set_logp, torch.zeros_like(set_logp))
