"""The exported policy (encoder + one decoder step) behind two onnxruntime sessions.

`OnnxPolicy.load` checks the manifest (every listed file present with its sha256, the
encoder/decoder input and output names) before it creates any session, and fails with
`ModelLoadError` saying what is wrong. Sessions run on the CPU execution provider with
explicit intra/inter-op thread counts (workers x threads <= cores).

Denormals. The decoder masks a node with -inf before its softmaxes; onnxruntime's (MLAS)
exponential clamps its argument at about -88.4, so every masked entry becomes a subnormal
float (~4e-39) that the softmax then sums, scales and multiplies into the glimpse. On x86
each subnormal operand or result takes a microcode assist: at 64 rollouts of 101 nodes a
step costs 3x what it costs with no node masked. A `Stepper` therefore runs each decoder
call with flush-to-zero / denormals-are-zero set in the calling thread's MXCSR, and restores
the thread's floating-point environment right after (`DenormalFlush`; x86-64 glibc, checked
once at first use; elsewhere, or with `flush_denormals=False`, calls run as they are). The
log-probs do not change: the flushed terms are below half an ulp of every sum they enter
(the softmax sums hold exp(0) = 1), and tests/test_decoding_fast_paths.py checks them bit for bit.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from service.inference.denormals import DenormalFlush
from service.inference.manifest import (
    DEFAULT_TRAINED_ON,
    ModelLoadError,
    StartGap,
    _read_manifest,
    _span_distance,
    gap_at_nearest_size,
    held_out_start_gap,
    verify_manifest,
)

__all__ = [
    "CACHE_NAMES",
    "DEFAULT_TRAINED_ON",
    "PROVIDER",
    "STEP_NAMES",
    "DenormalFlush",
    "EncoderCache",
    "ModelLoadError",
    "OnnxPolicy",
    "StartGap",
    "Stepper",
    "_read_manifest",
    "_span_distance",
    "gap_at_nearest_size",
    "held_out_start_gap",
    "verify_manifest",
]

CACHE_NAMES = ("node_embeddings", "glimpse_key", "glimpse_val", "logit_key", "graph_context")
STEP_NAMES = ("range_norm", "last_node", "remaining_range", "mask")
PROVIDER = "CPUExecutionProvider"


@dataclass(frozen=True)
class EncoderCache:
    """The encoder's fixed context for Bc instance rows, shared by every rollout of a row."""

    node_embeddings: np.ndarray  # (Bc, N+1, d)
    glimpse_key: np.ndarray  # (Bc, H, N+1, dk)
    glimpse_val: np.ndarray  # (Bc, H, N+1, dk)
    logit_key: np.ndarray  # (Bc, N+1, d)
    graph_context: np.ndarray  # (Bc, d)
    range_norm: np.ndarray  # (Bc,) float32

    @property
    def batch_size(self) -> int:
        return len(self.range_norm)

    @property
    def n_nodes(self) -> int:
        return self.node_embeddings.shape[1]

    def take(self, rows) -> EncoderCache:
        rows = np.asarray(rows, dtype=np.int64)
        return EncoderCache(*(np.ascontiguousarray(getattr(self, f)[rows]) for f in self._fields()))

    @staticmethod
    def concat(caches: list[EncoderCache]) -> EncoderCache:
        return EncoderCache(
            *(np.concatenate([getattr(c, f) for c in caches]) for f in EncoderCache._fields())
        )

    @staticmethod
    def _fields() -> tuple[str, ...]:
        return (*CACHE_NAMES, "range_norm")


class OnnxPolicy:
    """encode() once per instance batch, then step() once per decoding step."""

    def __init__(
        self,
        model_dir: Path,
        manifest: dict[str, Any],
        digests: dict[str, str],
        encoder,
        decoder,
        flush_denormals: bool = True,
    ):
        self.model_dir = model_dir
        self.manifest = manifest
        self.digests = digests
        self._encoder = encoder
        self._decoder = decoder
        self.flush_denormals = flush_denormals  # steppers run the decoder with FTZ/DAZ (module doc)

    @classmethod
    def load(
        cls,
        model_dir: str | Path,
        threads: int = 1,
        inter_op_threads: int = 1,
        flush_denormals: bool = True,
    ) -> OnnxPolicy:
        """Verify the manifest and its files, then create both sessions; raises ModelLoadError."""
        try:
            import onnxruntime as ort
        except ImportError as err:
            raise ModelLoadError(f"onnxruntime is not installed: {err}") from None
        if PROVIDER not in ort.get_available_providers():
            raise ModelLoadError(
                f"onnxruntime offers {ort.get_available_providers()}, not the required {PROVIDER}"
            )
        if threads < 1 or inter_op_threads < 1:
            raise ModelLoadError(f"threads must be >= 1, got {threads} / {inter_op_threads}")
        directory, manifest = _read_manifest(Path(model_dir))
        digests = verify_manifest(directory, manifest)

        def session(part: str):
            options = ort.SessionOptions()
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = inter_op_threads
            options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
            options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
            path = directory / manifest[part]["file"]
            try:
                sess = ort.InferenceSession(str(path), sess_options=options, providers=[PROVIDER])
            except Exception as err:  # onnxruntime raises its own exception types
                raise ModelLoadError(f"onnxruntime cannot load {path}: {err}") from None
            if PROVIDER not in sess.get_providers():
                raise ModelLoadError(f"{path} did not get the {PROVIDER}: {sess.get_providers()}")
            return sess

        encoder, decoder = session("encoder"), session("decoder")
        _check_names(encoder, ["coords", "range_norm"], list(CACHE_NAMES), "encoder")
        _check_names(decoder, [*CACHE_NAMES, *STEP_NAMES], ["log_probs"], "decoder")
        return cls(directory, manifest, digests, encoder, decoder, flush_denormals)

    @property
    def name(self) -> str:
        return str(self.manifest.get("name", "uav-route-policy"))

    @property
    def version(self) -> str:
        return str(self.manifest.get("version", "unknown"))

    @property
    def sha256(self) -> str:
        """One digest for the pair: sha256 of "<encoder sha256>:<decoder sha256>"."""
        enc = self.digests[self.manifest["encoder"]["file"]]
        dec = self.digests[self.manifest["decoder"]["file"]]
        return hashlib.sha256(f"{enc}:{dec}".encode()).hexdigest()

    @property
    def trained_on(self) -> dict[str, float]:
        """The n and R/s ranges the policy was trained on (manifest `trained_on`, else defaults)."""
        given = self.manifest.get("trained_on") or {}
        return {key: given.get(key, value) for key, value in DEFAULT_TRAINED_ON.items()}

    @property
    def validation_gap_cw_pct(self) -> float | None:
        """The policy's best validation gap to Clarke-Wright (%, manifest `validation`), if recorded."""
        validation = self.manifest.get("validation") or {}
        gaps = [validation.get(k) for k in ("greedy_gap_cw_pct", "multistart_gap_cw_pct")]
        gaps = [float(g) for g in gaps if isinstance(g, (int, float))]
        return min(gaps) if gaps else None

    def validation_gap_cw_pct_at(self, n_points: int, strategy: str | None = None) -> float | None:
        """The validation gap to Clarke-Wright (%) at the validated size nearest n_points.

        Uses the per-size figures (`greedy_gap_n20`, `multistart_gap_n50`, ...) when the
        manifest has them, else the overall `validation_gap_cw_pct`: the better of greedy
        and multistart, or only `strategy`'s ("greedy" or "multistart").
        """
        validation = self.manifest.get("validation") or {}
        found = gap_at_nearest_size(validation, n_points, strategy)
        if found is not None:
            return found[0]
        if strategy is None:
            return self.validation_gap_cw_pct
        overall = validation.get(f"{strategy}_gap_cw_pct")
        return float(overall) if isinstance(overall, (int, float)) else None

    def start_gap(self, n_points: int, range_norm: float, strategy: str | None = None) -> StartGap | None:
        """The manifest's best evidence of how far the policy's routes are from Clarke-Wright's
        on instances like this one (n points, normalised trip range R/s).

        Prefers the held-out sets `uav-route select --record-in` stored (`held_out`, when its
        `files_sha256` are the manifest's files): the narrowest set whose instances' R/s span
        holds `range_norm` (else the set whose span is nearest in log R/s), at its size
        nearest n_points. Without them, the run's validation figures at the nearest size."""
        found = held_out_start_gap(self.manifest, n_points, range_norm, strategy)
        if found is not None:
            return found
        gap = self.validation_gap_cw_pct_at(n_points, strategy)
        if gap is None:
            return None
        return StartGap(gap, "validation at the nearest validated size")

    @property
    def info(self) -> dict[str, Any]:
        return {"name": self.name, "version": self.version, "sha256": self.sha256}

    def encode(self, coords: np.ndarray, range_norm) -> EncoderCache:
        """coords (Bc, N+1, 2) or (N+1, 2) in the policy frame, range_norm (Bc,) or scalar."""
        coords = np.asarray(coords, dtype=np.float32)
        if coords.ndim == 2:
            coords = coords[None]
        range_norm = np.ascontiguousarray(
            np.broadcast_to(np.asarray(range_norm, dtype=np.float32), (coords.shape[0],))
        )
        outputs = self._encoder.run(
            list(CACHE_NAMES), {"coords": np.ascontiguousarray(coords), "range_norm": range_norm}
        )
        return EncoderCache(*outputs, range_norm=range_norm)

    def step(
        self, cache: EncoderCache, last_node: np.ndarray, remaining: np.ndarray, mask: np.ndarray
    ) -> np.ndarray:
        """log-probs (Bc, R, N+1) float32, -inf where `mask` (Bc, R, N+1) is False."""
        feeds = {
            "node_embeddings": cache.node_embeddings,
            "glimpse_key": cache.glimpse_key,
            "glimpse_val": cache.glimpse_val,
            "logit_key": cache.logit_key,
            "graph_context": cache.graph_context,
            "range_norm": cache.range_norm,
            "last_node": np.ascontiguousarray(last_node, dtype=np.int64),
            "remaining_range": np.ascontiguousarray(remaining, dtype=np.float32),
            "mask": np.ascontiguousarray(mask, dtype=bool),
        }
        return self._decoder.run(None, feeds)[0]

    def stepper(self, cache: EncoderCache, rollouts: int) -> Stepper:
        """A decoder step for a fixed (Bc, R) with pre-bound buffers (no per-step binding)."""
        flush = DenormalFlush.for_this_thread() if self.flush_denormals else None
        return Stepper(self._decoder, cache, rollouts, flush)


class Stepper:
    """One decoder step on pre-bound input/output buffers: the loop only copies the state in.

    The returned log-probs array is reused by the next call; consume it first. With a
    `DenormalFlush` each call runs with subnormals flushed (module doc; the same log-probs).
    """

    def __init__(self, session, cache: EncoderCache, rollouts: int, flush: DenormalFlush | None = None):
        import onnxruntime as ort

        batch, nodes = cache.batch_size, cache.n_nodes
        self.shape = (batch, rollouts, nodes)
        self.last_node = np.zeros((batch, rollouts), dtype=np.int64)
        self.remaining = np.zeros((batch, rollouts), dtype=np.float32)
        self.mask = np.zeros(self.shape, dtype=bool)
        self.log_probs = np.empty(self.shape, dtype=np.float32)
        self._session = session
        self._binding = session.io_binding()
        # OrtValues over numpy memory (no copy), kept alive with the binding
        arrays = {name: getattr(cache, name) for name in (*CACHE_NAMES, "range_norm")}
        arrays |= {"last_node": self.last_node, "remaining_range": self.remaining, "mask": self.mask}
        self._values = {name: ort.OrtValue.ortvalue_from_numpy(a) for name, a in arrays.items()}
        for name, value in self._values.items():
            self._binding.bind_ortvalue_input(name, value)
        self._binding.bind_output("log_probs", "cpu", 0, np.float32, self.shape, self.log_probs.ctypes.data)
        # onnxruntime's Python wrapper re-validates every call (~2 us; a greedy route makes ~n calls):
        # call the bound C++ session straight when this onnxruntime exposes it
        raw_session = getattr(session, "_sess", None)
        raw_binding = getattr(self._binding, "_iobinding", None)
        if raw_session is not None and raw_binding is not None and hasattr(raw_session, "run_with_iobinding"):
            self._run = lambda: raw_session.run_with_iobinding(raw_binding, None)
        else:  # pragma: no cover - other onnxruntime versions
            self._run = lambda: session.run_with_iobinding(self._binding)
        self.flushed = flush is not None
        if flush is not None:
            self._run = flush.wrap(self._run)

    def __call__(self, last_node, remaining, mask) -> np.ndarray:
        """log-probs (Bc, R, N+1) for flat or shaped (Bc*R[, N+1]) state arrays."""
        np.copyto(self.last_node, np.reshape(last_node, self.last_node.shape))
        np.copyto(self.remaining, np.reshape(remaining, self.remaining.shape), casting="same_kind")
        np.copyto(self.mask, np.reshape(mask, self.shape))
        return self.run()

    def run(self) -> np.ndarray:
        """log-probs for what the input buffers (`last_node`, `remaining`, `mask`) hold now."""
        self._run()
        return self.log_probs


def _check_names(session, inputs: list[str], outputs: list[str], part: str) -> None:
    got_in = [i.name for i in session.get_inputs()]
    got_out = [o.name for o in session.get_outputs()]
    if sorted(got_in) != sorted(inputs) or got_out != outputs:
        raise ModelLoadError(
            f"the {part} has inputs {got_in} and outputs {got_out}; expected {inputs} -> {outputs}"
        )
