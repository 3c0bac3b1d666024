"""Attention encoder-decoder routing policy (paper section IV, after Kool et al.).

The encoder runs once per instance and returns the fixed context the decoder needs
(node embeddings, glimpse keys/values, pointer keys, projected graph mean). One decoder
step maps (fixed context, last node, remaining range, mask) to log-probabilities over
the next node. That split is also the ONNX boundary (model_export/export.py).

Inputs live in the policy's normalised frame (service/core/features.py): the base at
the origin, the farthest point at distance 1, trip range r = R / s.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class PolicyConfig:
    embed_dim: int = 128
    n_heads: int = 8
    n_layers: int = 3
    ff_dim: int = 512
    tanh_clip: float = 10.0

    def to_dict(self) -> dict:
        return asdict(self)


def node_features(coords: torch.Tensor, range_norm: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Base features [2/r] (B, 1, 1) and point features [x, y, 2|p|/r] (B, N, 3)."""
    points = coords[:, 1:, :]
    inv = (2.0 / range_norm)[:, None, None]
    round_trip = points.norm(dim=-1, keepdim=True) * inv
    return inv, torch.cat([points, round_trip], dim=-1)


class SelfAttention(nn.Module):
    """Multi-head self-attention written out so ONNX export keeps the node axis dynamic.

    Parameter names match nn.MultiheadAttention (in_proj_weight/bias, out_proj).
    """

    def __init__(self, embed_dim: int, n_heads: int):
        super().__init__()
        self.n_heads = n_heads
        self.in_proj_weight = nn.Parameter(torch.empty(3 * embed_dim, embed_dim))
        self.in_proj_bias = nn.Parameter(torch.zeros(3 * embed_dim))
        self.out_proj = nn.Linear(embed_dim, embed_dim)
        nn.init.xavier_uniform_(self.in_proj_weight)
        nn.init.zeros_(self.out_proj.bias)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        batch, nodes, d = h.shape
        dk = d // self.n_heads
        qkv = nn.functional.linear(h, self.in_proj_weight, self.in_proj_bias)
        q, k, v = qkv.reshape(batch, nodes, 3, self.n_heads, dk).permute(2, 0, 3, 1, 4)
        weights = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(dk), dim=-1)
        out = (weights @ v).permute(0, 2, 1, 3).reshape(batch, nodes, d)
        return self.out_proj(out)


class EncoderLayer(nn.Module):
    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.attn = SelfAttention(cfg.embed_dim, cfg.n_heads)
        self.norm1 = nn.LayerNorm(cfg.embed_dim)
        self.ff = nn.Sequential(
            nn.Linear(cfg.embed_dim, cfg.ff_dim), nn.ReLU(), nn.Linear(cfg.ff_dim, cfg.embed_dim)
        )
        self.norm2 = nn.LayerNorm(cfg.embed_dim)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        h = self.norm1(h + self.attn(h))
        return self.norm2(h + self.ff(h))


class Encoder(nn.Module):
    """coords (B, N+1, 2), range_norm (B,) -> fixed decoder context."""

    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.cfg = cfg
        d = cfg.embed_dim
        self.embed_base = nn.Linear(1, d)
        self.embed_points = nn.Linear(3, d)
        self.layers = nn.ModuleList([EncoderLayer(cfg) for _ in range(cfg.n_layers)])
        self.project_kv = nn.Linear(d, 3 * d, bias=False)  # glimpse key, glimpse value, pointer key
        self.project_graph = nn.Linear(d, d, bias=False)

    def forward(self, coords: torch.Tensor, range_norm: torch.Tensor):
        base_feat, point_feat = node_features(coords, range_norm)
        h = torch.cat([self.embed_base(base_feat), self.embed_points(point_feat)], dim=1)
        for layer in self.layers:
            h = layer(h)
        batch, nodes, d = h.shape
        heads = self.cfg.n_heads
        glimpse_key, glimpse_val, logit_key = self.project_kv(h).chunk(3, dim=-1)

        def split_heads(x: torch.Tensor) -> torch.Tensor:
            return x.reshape(batch, nodes, heads, d // heads).permute(0, 2, 1, 3)

        graph_context = self.project_graph(h.mean(dim=1))
        return h, split_heads(glimpse_key), split_heads(glimpse_val), logit_key, graph_context


class DecoderStep(nn.Module):
    """One step: fixed context (batch Bc) and per-rollout state (Bc, R) -> log-probs (Bc, R, N+1)."""

    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.cfg = cfg
        d = cfg.embed_dim
        self.project_step = nn.Linear(d + 2, d, bias=False)
        self.project_out = nn.Linear(d, d, bias=False)

    def forward(
        self,
        node_embeddings: torch.Tensor,
        glimpse_key: torch.Tensor,
        glimpse_val: torch.Tensor,
        logit_key: torch.Tensor,
        graph_context: torch.Tensor,
        range_norm: torch.Tensor,
        last_node: torch.Tensor,
        remaining_range: torch.Tensor,
        mask: torch.Tensor,
    ) -> torch.Tensor:
        batch, rollouts = last_node.shape
        d = self.cfg.embed_dim
        heads = self.cfg.n_heads
        h_last = node_embeddings.gather(1, last_node.unsqueeze(-1).expand(batch, rollouts, d))
        step = torch.cat(
            [
                h_last,
                (remaining_range / range_norm[:, None]).unsqueeze(-1),
                remaining_range.unsqueeze(-1),
            ],
            dim=-1,
        )
        query = graph_context[:, None, :] + self.project_step(step)  # (Bc, R, d)
        q = query.reshape(batch, rollouts, heads, d // heads).permute(0, 2, 1, 3)  # (Bc, H, R, dk)
        compat = q @ glimpse_key.transpose(-1, -2) / math.sqrt(d // heads)  # (Bc, H, R, N+1)
        blocked = ~mask[:, None, :, :]
        compat = compat.masked_fill(blocked, float("-inf"))
        glimpse = torch.softmax(compat, dim=-1) @ glimpse_val  # (Bc, H, R, dk)
        glimpse = self.project_out(glimpse.permute(0, 2, 1, 3).reshape(batch, rollouts, d))
        logits = glimpse @ logit_key.transpose(-1, -2) / math.sqrt(d)  # (Bc, R, N+1)
        logits = self.cfg.tanh_clip * torch.tanh(logits)
        logits = logits.masked_fill(~mask, float("-inf"))
        return torch.log_softmax(logits, dim=-1)


class AttentionPolicy(nn.Module):
    def __init__(self, cfg: PolicyConfig | None = None):
        super().__init__()
        self.cfg = cfg or PolicyConfig()
        self.encoder = Encoder(self.cfg)
        self.decoder = DecoderStep(self.cfg)
