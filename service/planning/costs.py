"""The decoding cost model: predicted wall times of the policy's encoder, decoder steps and
Clarke-Wright on this process, measured at warm-up (`calibrate`), that `auto` plans with."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from service.core.instance import Instance
from service.inference.decoding import BeamSearch, DecodeContext, Greedy, Multistart, Sampling
from service.inference.onnx_policy import OnnxPolicy
from service.inference.problems import RoutingBatch
from service.solvers.clarke_wright import clarke_wright_trips
from service.timing import TIMING

_DEFAULTS = TIMING.cost_model_defaults


@dataclass
class CostModel:
    """Predicted wall times (ms) of decoding on this process, fitted by `calibrate` at warm-up.

    encoder_ms = e0 + e1 * rows * nodes + e2 * rows * nodes^2
    step_ms    = s0 + s1 * rows * nodes          (one decoder call plus the numpy step)
    clarke_wright_ms = c0 + c1 * n. Defaults: the timing model's `cost_model_defaults`.
    """

    encoder: tuple[float, float, float] = _DEFAULTS.encoder_ms
    step: tuple[float, float] = _DEFAULTS.step_ms
    beam_factor: float = _DEFAULTS.beam_factor  # beam steps also re-index the state
    steps_per_point: float = _DEFAULTS.steps_per_point  # greedy rollout length / n for this model
    clarke_wright: tuple[float, float] = _DEFAULTS.clarke_wright_ms
    calibrated: bool = False

    def cw_ms(self, n_points: int) -> float:
        return self.clarke_wright[0] + self.clarke_wright[1] * n_points

    def encoder_ms(self, rows: int, nodes: int) -> float:
        e0, e1, e2 = self.encoder
        return e0 + e1 * rows * nodes + e2 * rows * nodes * nodes

    def step_ms(self, rows: int, nodes: int) -> float:
        s0, s1 = self.step
        return s0 + s1 * rows * nodes

    def greedy_ms(self, groups: int, nodes: int) -> float:
        steps = self.steps_per_point * (nodes - 1) + 2
        return self.encoder_ms(groups, nodes) + steps * self.step_ms(groups, nodes)


def _timed(fn, repeats: int = 3) -> float:
    """Median wall time of fn() in ms."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000.0)
    return float(np.median(times))


def calibrate(policy: OnnxPolicy, rng: np.random.Generator | None = None) -> CostModel:
    """Fit the cost model to timings on this process (encoder and decoder-step grids, greedy length)."""
    rng = rng or np.random.default_rng(0)
    many_rows_factor = TIMING.calibration_rollout_steps_factor

    def instance(n: int) -> Instance:
        return Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (n, 2)))

    # encoder: rows x nodes grid
    enc_x, enc_y = [], []
    for rows, n in ((1, 20), (1, 100), (1, 200), (8, 50), (4, 150)):
        batch = RoutingBatch.whole(instance(n))
        coords = np.repeat(batch.policy_coords(1), rows, axis=0)
        range_norm = np.repeat(batch.range_norm, rows)
        ms = _timed(lambda c=coords, r=range_norm: policy.encode(c, r))
        nodes = n + 1
        enc_x.append([1.0, rows * nodes, rows * nodes * nodes])
        enc_y.append(ms)
    encoder = _nonnegative_fit(np.array(enc_x), np.array(enc_y))

    # decoder steps: full rollouts at several rollouts x nodes, timed per step
    step_x, step_y, lengths = [], [], []
    for strategy, n in ((Greedy(), 20), (Greedy(), 100), (Multistart(False), 40), (Sampling(64), 100)):
        inst = instance(n)
        context = DecodeContext(policy, RoutingBatch.whole(inst))
        context.cache(strategy.transforms if isinstance(strategy, Multistart) else 1)
        t0 = time.perf_counter()
        decoded = strategy.decode(context)
        ms = (time.perf_counter() - t0) * 1000.0
        rows = {Greedy: 1, Multistart: n, Sampling: 64}[type(strategy)]
        steps = n + len(decoded.trips) if rows == 1 else many_rows_factor * (n + len(decoded.trips))
        step_x.append([1.0, rows * (n + 1)])
        step_y.append(ms / steps)
        if rows == 1:
            lengths.append(steps / n)
    step = _nonnegative_fit(np.array(step_x), np.array(step_y))

    # beam: per-step overhead against the plain step
    n = 60
    context = DecodeContext(policy, RoutingBatch.whole(instance(n)))
    context.cache(1)
    t0 = time.perf_counter()
    decoded = BeamSearch(32).decode(context)
    beam_step_ms = (time.perf_counter() - t0) * 1000.0 / (n + len(decoded.trips))
    plain = step[0] + step[1] * 32 * (n + 1)
    # Clarke-Wright: linear in n over the sizes the service sees
    cw_x, cw_y = [], []
    for n in (100, 400):
        inst = instance(n)
        cw_x.append([1.0, n])
        cw_y.append(_timed(lambda i=inst: clarke_wright_trips(i), repeats=2))
    clarke_wright = _nonnegative_fit(np.array(cw_x), np.array(cw_y))
    return CostModel(
        clarke_wright=(float(clarke_wright[0]), float(clarke_wright[1])),
        encoder=(float(encoder[0]), float(encoder[1]), float(encoder[2])),
        step=(float(step[0]), float(step[1])),
        beam_factor=float(max(1.0, beam_step_ms / plain)),
        steps_per_point=float(max(lengths) * many_rows_factor),
        calibrated=True,
    )


def _nonnegative_fit(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least squares on relative error with non-negative coefficients (drops negative terms)."""
    weights = 1.0 / np.maximum(y, 1e-3)
    active = list(range(x.shape[1]))
    while True:
        coef, *_ = np.linalg.lstsq(x[:, active] * weights[:, None], y * weights, rcond=None)
        if (coef >= 0).all() or len(active) == 1:
            full = np.zeros(x.shape[1])
            full[active] = np.maximum(coef, 0.0)
            return full
        active.pop(int(np.argmin(coef)))
