"""Export a trained policy to ONNX (encoder + one decoder step) with a manifest.

Files written to the output directory:
- `encoder.onnx`: coords (B, N+1, 2), range_norm (B,) -> node_embeddings, glimpse_key,
  glimpse_val, logit_key, graph_context (run once per instance);
- `decoder.onnx`: that fixed context plus range_norm (B,), last_node (B, R) int64,
  remaining_range (B, R), mask (B, R, N+1) bool -> log_probs (B, R, N+1);
- `policy.pt`: the torch weights and config (for resuming / fine-tuning);
- `manifest.json`: opset, input/output names, normalisation, training config and
  duration, validation figures, and the sha256 of every file;
- with `--trainer-state`: `trainer_state.pt` (the checkpoint itself, to resume from) and
  `train_log.csv` + `train_curve.png` from the run's full history (`--history-from`, e.g.
  last.pt, which may have run past the exported best epoch), their sha256 under
  `training_files` (not needed for serving, so the server does not check them).
"""

from __future__ import annotations

import csv
import json
import shutil
import time
from pathlib import Path

import onnx
import torch
from torch import nn

from model_export.decoder_graph import decoder_step_graph
from model_export.model import AttentionPolicy, PolicyConfig
from service.checksum import sha256_file

OPSET = 17
ENCODER_INPUTS = ["coords", "range_norm"]
ENCODER_OUTPUTS = ["node_embeddings", "glimpse_key", "glimpse_val", "logit_key", "graph_context"]
DECODER_INPUTS = ENCODER_OUTPUTS + ["range_norm", "last_node", "remaining_range", "mask"]
DECODER_OUTPUTS = ["log_probs"]
NORMALISATION = (
    "service.core.features.policy_frame: coords minus the base, divided by s = the largest "
    "base-to-point distance; range_norm = R / s; remaining_range in the same unit"
)


class _Encoder(nn.Module):
    def __init__(self, policy: AttentionPolicy):
        super().__init__()
        self.encoder = policy.encoder

    def forward(self, coords, range_norm):
        return self.encoder(coords, range_norm)


def export_policy(
    policy: AttentionPolicy,
    out_dir: str | Path,
    name: str = "uav-route-attention",
    version: str = "0",
    training: dict | None = None,
    validation: dict | None = None,
    trained_on: dict | None = None,
    training_files: dict | None = None,
) -> dict:
    """Write the ONNX pair, the torch weights and the manifest; returns the manifest.

    `training_files` ({file: sha256, bytes}, from `write_training_files`) goes into the
    manifest as it is."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    policy = policy.eval().cpu()
    cfg = policy.cfg
    batch, nodes = 2, 11
    coords = torch.rand(batch, nodes, 2) * 2 - 1
    coords[:, 0] = 0.0
    range_norm = torch.full((batch,), 4.0)
    torch.onnx.export(
        _Encoder(policy),
        (coords, range_norm),
        out / "encoder.onnx",
        input_names=ENCODER_INPUTS,
        output_names=ENCODER_OUTPUTS,
        dynamic_axes={
            "coords": {0: "batch", 1: "nodes"},
            "range_norm": {0: "batch"},
            "node_embeddings": {0: "batch", 1: "nodes"},
            "glimpse_key": {0: "batch", 2: "nodes"},
            "glimpse_val": {0: "batch", 2: "nodes"},
            "logit_key": {0: "batch", 1: "nodes"},
            "graph_context": {0: "batch"},
        },
        opset_version=OPSET,
        dynamo=False,
    )
    # the decoder step is built by hand (model_export.decoder_graph): fewer kernels per call
    onnx.save(decoder_step_graph(policy.decoder, OPSET), out / "decoder.onnx")
    torch.save({"policy": policy.state_dict(), "config": cfg.to_dict()}, out / "policy.pt")
    files = ["encoder.onnx", "decoder.onnx", "policy.pt"]
    manifest = {
        "name": name,
        "version": version,
        "exported_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "opset": OPSET,
        "policy_config": cfg.to_dict(),
        "encoder": {"file": "encoder.onnx", "inputs": ENCODER_INPUTS, "outputs": ENCODER_OUTPUTS},
        "decoder": {"file": "decoder.onnx", "inputs": DECODER_INPUTS, "outputs": DECODER_OUTPUTS},
        "normalisation": NORMALISATION,
        "trained_on": trained_on or {},
        "training": training or {},
        "validation": validation or {},
        "files": {f: {"sha256": sha256_file(out / f), "bytes": (out / f).stat().st_size} for f in files},
    }
    if training_files:
        manifest["training_files"] = training_files
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def write_training_files(checkpoint: str | Path, history: list[dict], out_dir: str | Path) -> dict:
    """Copy the trainer checkpoint next to the export, write its log and curve; {file: sha256, bytes}."""
    from model_export.train import plot_curve

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(checkpoint, out / "trainer_state.pt")
    names = ["trainer_state.pt"]
    if history:
        with (out / "train_log.csv").open("w", newline="") as handle:
            fields = list(dict.fromkeys(key for row in history for key in row))  # later phases add columns
            writer = csv.DictWriter(handle, fieldnames=fields)
            writer.writeheader()
            writer.writerows(history)
        names.append("train_log.csv")
        plot_curve(history, out / "train_curve.png")
        if (out / "train_curve.png").exists():
            names.append("train_curve.png")
    return {f: {"sha256": sha256_file(out / f), "bytes": (out / f).stat().st_size} for f in names}


def load_policy(checkpoint: str | Path) -> tuple[AttentionPolicy, dict]:
    """A policy from a trainer checkpoint (last.pt/best.pt) or an exported policy.pt."""
    state = torch.load(checkpoint, map_location="cpu", weights_only=False)
    raw_cfg = state.get("config", {})
    cfg = PolicyConfig(**raw_cfg.get("policy", raw_cfg if "embed_dim" in raw_cfg else {}))
    policy = AttentionPolicy(cfg)
    policy.load_state_dict(state["policy"])
    return policy, state


def trained_on_ranges(config: dict | None) -> dict:
    """Problem sizes and normalised ranges the training distribution covered (model_export/data.py)."""
    if not config or not config.get("phases"):
        return {}
    n_min = min(p["n_min"] for p in config["phases"])
    n_max = max(p["n_max"] for p in config["phases"])
    # data.sample_instances draws r log-uniformly in [2, max(3, 0.7124 sqrt(n A) + 1)], A <= 4.
    return {
        "n_min": n_min,
        "n_max": n_max,
        "range_norm_min": 2.0,
        "range_norm_max": round(max(3.0, 0.7124 * (n_max * 4.0) ** 0.5 + 1.0), 2),
    }


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="uav-route export", description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", nargs="?", help="trainer checkpoint (.pt); omit with --untrained")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--untrained", action="store_true", help="export a freshly initialised policy")
    parser.add_argument("--name", default="uav-route-attention")
    parser.add_argument("--version", default="0")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--notes", default="", help="free text for the manifest: machine, wall time, caveats")
    parser.add_argument(
        "--trainer-state",
        action="store_true",
        help="also copy the checkpoint as trainer_state.pt and write train_log.csv / train_curve.png",
    )
    parser.add_argument(
        "--history-from",
        help="checkpoint whose (longer) history goes into the log and curve; default: the checkpoint",
    )
    args = parser.parse_args(argv)
    if args.untrained:
        torch.manual_seed(args.seed)
        policy, state = AttentionPolicy(), {}
    elif args.checkpoint:
        policy, state = load_policy(args.checkpoint)
    else:
        parser.error("give a checkpoint or --untrained")
    history = state.get("history", [])
    training_files = None
    if args.trainer_state:
        if not args.checkpoint:
            parser.error("--trainer-state needs a trainer checkpoint")
        full = (
            torch.load(args.history_from, map_location="cpu", weights_only=False)
            if args.history_from
            else state
        )
        full_history = full.get("history", [])
        if full_history[: len(history)] != history:
            parser.error(f"{args.history_from}: its history does not continue {args.checkpoint}'s")
        training_files = write_training_files(args.checkpoint, full_history, args.out)
    training = {
        "config": state.get("config"),
        "steps": state.get("step"),
        "epochs": state.get("epoch"),
        "train_time_s": state.get("elapsed_s"),
        "data_seed": (state.get("config") or {}).get("seed"),
        "validation_seed": (state.get("config") or {}).get("val_seed"),
        "history": history,
        "notes": args.notes,
    }
    manifest = export_policy(
        policy,
        args.out,
        args.name,
        args.version,
        training,
        history[-1] if history else {},
        trained_on_ranges(state.get("config")),
        training_files,
    )
    print(json.dumps({k: manifest[k] for k in ("name", "version", "files")}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
