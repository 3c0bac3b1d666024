"""The model directory's manifest: reading it, checking every listed file's sha256
(`ModelLoadError` when something is wrong), the `trained_on` defaults, and the recorded
gaps to Clarke-Wright (per-size validation figures, held-out sets by R/s span)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from service.checksum import sha256_file

# What the policy was trained on when the manifest does not say (`trained_on`).
DEFAULT_TRAINED_ON = {"n_min": 10, "n_max": 200, "range_norm_min": 2.0, "range_norm_max": 30.0}


@dataclass(frozen=True)
class StartGap:
    """A recorded gap of the policy to Clarke-Wright (%) and which figure of the manifest it is."""

    gap_pct: float
    source: str


def gap_at_nearest_size(
    figures: dict, n_points: int, strategy: str | None = None
) -> tuple[float, int] | None:
    """(gap, size) from per-size figures (`greedy_gap_n20`, `multistart_gap_n50`, ...) at the
    size nearest n_points (ties: the smaller size): the better of greedy and multistart, or
    only `strategy`'s. None when there are no per-size figures."""
    by_size: dict[int, float] = {}
    prefixes = ("greedy_gap_n", "multistart_gap_n") if strategy is None else (f"{strategy}_gap_n",)
    for key, value in figures.items():
        for prefix in prefixes:
            if key.startswith(prefix) and isinstance(value, (int, float)):
                size = int(key[len(prefix) :])
                by_size[size] = min(by_size.get(size, float("inf")), float(value))
    if not by_size:
        return None
    nearest = min(by_size, key=lambda size: (abs(size - n_points), size))
    return by_size[nearest], nearest


def _span_distance(held_out_set: dict, range_norm: float) -> tuple[float, float]:
    """Sort key: (how far log R/s lies outside the set's span, the span's width in log R/s)."""
    low, high = np.log(held_out_set["range_norm_min"]), np.log(held_out_set["range_norm_max"])
    r = np.log(max(range_norm, 1e-300))
    return max(low - r, r - high, 0.0), high - low


class ModelLoadError(RuntimeError):
    """The model directory cannot be served: missing file, checksum mismatch, wrong interface."""


def _read_manifest(model_dir: Path) -> tuple[Path, dict[str, Any]]:
    """The manifest of `model_dir`, or of `model_dir/policy` when the parent is given."""
    for directory in (model_dir, model_dir / "policy"):
        path = directory / "manifest.json"
        if path.is_file():
            try:
                return directory, json.loads(path.read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError) as err:
                raise ModelLoadError(f"cannot read {path}: {err}") from None
    raise ModelLoadError(f"no manifest.json in {model_dir} (nor in {model_dir / 'policy'})")


def verify_manifest(model_dir: Path, manifest: dict[str, Any]) -> dict[str, str]:
    """The files serving reads (the ONNX encoder and decoder) exist with the manifest's sha256, and
    every other listed file that is there has its sha256 (a serving image leaves the trainer's
    `policy.pt` out); returns {file: sha256} of the files checked."""
    files = manifest.get("files")
    if not isinstance(files, dict) or not files:
        raise ModelLoadError(f"{model_dir / 'manifest.json'} lists no files with their sha256")
    served = {(manifest.get(part) or {}).get("file") for part in ("encoder", "decoder")}
    digests: dict[str, str] = {}
    problems: list[str] = []
    for name, entry in files.items():
        expected = entry.get("sha256") if isinstance(entry, dict) else None
        path = model_dir / name
        if not expected:
            problems.append(f"{name}: no sha256 in the manifest")
        elif not path.is_file():
            if name in served:
                problems.append(f"{name}: missing")
        else:
            actual = sha256_file(path)
            if actual != expected:
                problems.append(f"{name}: sha256 {actual} does not match the manifest's {expected}")
            digests[name] = actual
    for part in ("encoder", "decoder"):
        file = (manifest.get(part) or {}).get("file")
        if not file:
            problems.append(f"the manifest names no {part} file")
        elif file not in files:
            problems.append(f"the {part} file {file} has no sha256 in the manifest")
    if problems:
        raise ModelLoadError(f"model in {model_dir} failed verification: " + "; ".join(problems))
    return digests


def held_out_start_gap(
    manifest: dict[str, Any], n_points: int, range_norm: float, strategy: str | None = None
) -> StartGap | None:
    """The gap from the held-out sets `uav-route select --record-in` stored (`held_out`, when
    its `files_sha256` are the manifest's files): the narrowest set whose instances' R/s span
    holds `range_norm` (else the set whose span is nearest in log R/s), at its size nearest
    n_points. None when there is no such figure."""
    held_out = manifest.get("held_out") or {}
    files_sha256 = {name: entry.get("sha256") for name, entry in (manifest.get("files") or {}).items()}
    if held_out.get("files_sha256") != files_sha256:
        held_out = {}  # recorded for other files (or without saying which): not evidence
    sets = [s for s in held_out.get("sets", []) if s.get("figures")]
    if sets:
        chosen = min(sets, key=lambda s: _span_distance(s, range_norm))
        found = gap_at_nearest_size(chosen["figures"], n_points, strategy)
        if found is not None:
            gap, size = found
            span = f"R/s {chosen['range_norm_min']:.2f}-{chosen['range_norm_max']:.2f}"
            return StartGap(gap, f"held-out set `{chosen['name']}` ({span}) at n = {size}")
    return None
