"""The decoding cost model: predicted wall times of the policy's encoder, decoder steps and
Clarke-Wright on this process, that `auto` plans with: CPU times fitted at warm-up
(`calibrate`), times how fast the machine runs them now against that fit (`CostModel.speed`),
times the share of a core the planning thread gets now (`CostModel.pace`); both followed
plan by plan."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from service.core.instance import Instance
from service.inference.decoding import BeamSearch, DecodeContext, Greedy, Multistart, Sampling
from service.inference.onnx_policy import OnnxPolicy
from service.inference.problems import RoutingBatch
from service.solvers.clarke_wright import clarke_wright_trips
from service.timing import TIMING
from service.timing.running import toward_in_logs

_DEFAULTS = TIMING.cost_model_defaults


@dataclass
class CostModel:
    """Predicted wall times (ms) of decoding on this process: `pace` times `speed` times the
    CPU times of the planning thread fitted by `calibrate` at warm-up,

    encoder_ms = pace * speed * (e0 + e1 * rows * nodes + e2 * rows * nodes^2)
    step_ms    = pace * speed * (s0 + s1 * rows * nodes)    (one decoder call plus the numpy step)
    clarke_wright_ms = pace * speed * c0 * n^c1. Defaults: the timing model's `cost_model_defaults`.

    `pace` is wall time over CPU time: how much of the time the planning thread gets a core
    (above 1 when other processes or threads compete for the cores). It starts at the
    warm-up's own ratio and follows the plans (`observe`: a running mean in logarithms, the
    timing model's `cost_model_pace`), so a model fitted on a busy machine predicts the idle
    machine's times once it is idle, and the other way round.

    `speed` is CPU time observed over CPU time fitted: a fit is one sample of the warm-up, which
    a start-up beside other work can make half as fast again as the decodes that follow. It
    starts at 1 and follows the runs the fit predicts exactly, complete one-group greedy decodes
    and Clarke-Wright (`observe_speed`, the timing model's `cost_model_speed`). Clarke-Wright runs
    in every `auto` plan and every fallback (the sweep replaces it only from 700 points), so a
    fit that came out slow cannot keep the policy out for good.
    """

    encoder: tuple[float, float, float] = _DEFAULTS.encoder_ms
    step: tuple[float, float] = _DEFAULTS.step_ms
    beam_factor: float = _DEFAULTS.beam_factor  # beam steps also re-index the state
    steps_per_point: float = _DEFAULTS.steps_per_point  # greedy rollout length / n for this model
    clarke_wright: tuple[float, float] = _DEFAULTS.clarke_wright_ms
    calibrated: bool = False
    pace: float = 1.0
    observations: int = 0
    speed: float = 1.0
    speed_observations: int = 0

    @property
    def scale(self) -> float:
        """What the CPU-time fits are multiplied by to predict wall times now."""
        return self.pace * self.speed

    def cw_ms(self, n_points: int) -> float:
        return self.scale * self._cw_fitted_ms(n_points)

    def encoder_ms(self, rows: int, nodes: int) -> float:
        return self.scale * self._encoder_fitted_ms(rows, nodes)

    def step_ms(self, rows: int, nodes: int) -> float:
        return self.scale * self._step_fitted_ms(rows, nodes)

    def greedy_ms(self, groups: int, nodes: int) -> float:
        return self.scale * self._greedy_fitted_ms(groups, nodes)

    def observe(self, wall_ms: float, cpu_ms: float) -> None:
        """Move `pace` towards one plan's wall time over its planning thread's CPU time, when
        that CPU time is the timing model's `min_cpu_ms` or more."""
        settings = TIMING.cost_model_pace
        if not cpu_ms >= settings.min_cpu_ms:
            return
        self.pace = toward_in_logs(self.pace, wall_ms / cpu_ms, settings.weight, settings.min, settings.max)
        self.observations += 1

    def observe_speed(self, cpu_ms: float, fitted_ms: float) -> None:
        """Move `speed` towards one run's CPU time over the fit's CPU time for it, when that
        fitted time is the timing model's `min_fitted_ms` or more."""
        settings = TIMING.cost_model_speed
        if not (fitted_ms >= settings.min_fitted_ms and cpu_ms > 0.0):
            return
        self.speed = toward_in_logs(
            self.speed, cpu_ms / fitted_ms, settings.weight, settings.min, settings.max
        )
        self.speed_observations += 1

    def observe_clarke_wright(self, n_points: int, cpu_ms: float) -> None:
        """One Clarke-Wright run of `n_points` that took `cpu_ms` of the planning thread."""
        self.observe_speed(cpu_ms, self._cw_fitted_ms(n_points))

    def observe_greedy(self, nodes: int, steps: int, cpu_ms: float) -> None:
        """One complete greedy decode of one group (encoder and `steps` decoder steps)."""
        self.observe_speed(cpu_ms, self._encoder_fitted_ms(1, nodes) + steps * self._step_fitted_ms(1, nodes))

    def summary(self) -> str:
        """One line for the log: the predictions `auto` gates on at n = 100 and 200, and the pace."""
        return (
            f"greedy {self.greedy_ms(1, 101):.1f} / {self.greedy_ms(1, 201):.1f} ms and Clarke-Wright "
            f"{self.cw_ms(100):.2f} / {self.cw_ms(200):.2f} ms at n = 100 / 200 (pace {self.pace:.2f}, "
            f"speed {self.speed:.2f})"
        )

    def _cw_fitted_ms(self, n_points: int) -> float:
        c0, c1 = self.clarke_wright
        return c0 * max(n_points, 1) ** c1

    def _encoder_fitted_ms(self, rows: int, nodes: int) -> float:
        e0, e1, e2 = self.encoder
        return e0 + e1 * rows * nodes + e2 * rows * nodes * nodes

    def _step_fitted_ms(self, rows: int, nodes: int) -> float:
        s0, s1 = self.step
        return s0 + s1 * rows * nodes

    def _greedy_fitted_ms(self, groups: int, nodes: int) -> float:
        steps = self.steps_per_point * (nodes - 1) + 2
        return self._encoder_fitted_ms(groups, nodes) + steps * self._step_fitted_ms(groups, nodes)


def _bounded_pace(pace: float) -> float:
    """`pace` within the timing model's `cost_model_pace` bounds."""
    settings = TIMING.cost_model_pace
    return min(max(pace, settings.min), settings.max)


def _timed(fn, repeats: int = 3) -> float:
    """Median CPU time of this thread in fn(), in ms."""
    times = []
    for _ in range(repeats):
        t0 = time.thread_time()
        fn()
        times.append((time.thread_time() - t0) * 1000.0)
    return float(np.median(times))


def calibrate(policy: OnnxPolicy, rng: np.random.Generator | None = None) -> CostModel:
    """Fit the cost model to this thread's CPU times (encoder and decoder-step grids, greedy
    length, Clarke-Wright); its pace starts at the calibration's wall over CPU time."""
    rng = rng or np.random.default_rng(0)
    wall_0, cpu_0 = time.perf_counter(), time.thread_time()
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
        runs = []
        for _ in range(3):  # the median of three: a single rollout's time varies by a third
            context = DecodeContext(policy, RoutingBatch.whole(inst))  # as a plan's: no cached distances
            context.cache(strategy.transforms if isinstance(strategy, Multistart) else 1)
            t0 = time.thread_time()
            decoded = strategy.decode(context)
            runs.append((time.thread_time() - t0) * 1000.0)
        ms = float(np.median(runs))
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
    t0 = time.thread_time()
    decoded = BeamSearch(32).decode(context)
    beam_step_ms = (time.thread_time() - t0) * 1000.0 / (n + len(decoded.trips))
    plain = step[0] + step[1] * 32 * (n + 1)
    # Clarke-Wright: c0 * n^c1, fitted in logarithms over the sizes where it takes a millisecond
    # or more (a line through n = 100 and 400 under-predicts n = 1000 by a quarter)
    sizes = (100, 300, 1000)
    cw_ms = []
    for n in sizes:  # a fresh instance each run: an instance keeps its distance matrix
        fresh = iter([instance(n) for _ in range(3)])
        cw_ms.append(_timed(lambda f=fresh: clarke_wright_trips(next(f)), repeats=3))
    slope, intercept = np.polyfit(np.log(sizes), np.log(cw_ms), 1)
    pace = (time.perf_counter() - wall_0) / max(time.thread_time() - cpu_0, 1e-9)
    return CostModel(
        clarke_wright=(float(math.exp(intercept)), float(slope)),
        encoder=(float(encoder[0]), float(encoder[1]), float(encoder[2])),
        step=(float(step[0]), float(step[1])),
        beam_factor=float(max(1.0, beam_step_ms / plain)),
        steps_per_point=float(max(lengths) * many_rows_factor),
        calibrated=True,
        pace=_bounded_pace(float(pace)),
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
