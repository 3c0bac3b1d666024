"""Prometheus metrics, one registry per app (no import-time globals).

With several uvicorn workers `uav-route serve --workers N` sets PROMETHEUS_MULTIPROC_DIR
before the workers start; /metrics then aggregates every worker's values. The usual
deployment is one worker per container, scaled by replicas.
"""

from __future__ import annotations

import os
import re
import time

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)

from service.planning.result import ModelInfo

LATENCY_BUCKETS_S = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0)
POINTS_BUCKETS = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)
KNOWN_STRATEGIES = frozenset({"greedy", "sample", "beam", "multistart", "clarke-wright", "sweep", "none"})
_LABEL_SAFE = re.compile(r"^[a-z0-9_.+-]{1,32}$")


def strategy_label(strategy: object) -> str:
    """A bounded label value: the known strategies, `<name>+refine` forms, else `other`."""
    text = str(strategy)
    base = text.split("+", 1)[0]
    return text if base in KNOWN_STRATEGIES and _LABEL_SAFE.match(text) else "other"


def multiprocess_dir() -> str | None:
    return os.environ.get("PROMETHEUS_MULTIPROC_DIR") or None


class Metrics:
    """Every metric the service exports; names follow Prometheus conventions (base units, _total)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        reg = self.registry
        self.request_duration = Histogram(
            "uav_route_request_duration_seconds",
            "POST /route wall time, request received to response sent, by strategy and HTTP status",
            ["strategy", "status"],
            buckets=LATENCY_BUCKETS_S,
            registry=reg,
        )
        self.inference_duration = Histogram(
            "uav_route_inference_duration_seconds",
            "Planner compute time (decoding and refinement) as the planner reports it, by strategy",
            ["strategy"],
            buckets=LATENCY_BUCKETS_S,
            registry=reg,
        )
        self.instance_points = Histogram(
            "uav_route_instance_points",
            "Task points per routed request",
            buckets=POINTS_BUCKETS,
            registry=reg,
        )
        self.budget_misses = Counter(
            "uav_route_budget_misses_total",
            "Routed requests whose wall time exceeded their latency budget",
            ["strategy"],
            registry=reg,
        )
        self.rejected = Counter(
            "uav_route_rejected_requests_total",
            "Requests refused with a 4xx, by reason",
            ["reason"],
            registry=reg,
        )
        self.fallbacks = Counter(
            "uav_route_fallbacks_total",
            "Answers from the classical fallback instead of the learned planner, by cause",
            ["cause"],
            registry=reg,
        )
        self.in_flight = Gauge(
            "uav_route_requests_in_flight",
            "POST /route requests being handled",
            registry=reg,
            multiprocess_mode="livesum",
        )
        self.ready = Gauge(
            "uav_route_ready",
            "1 when the learned model is loaded and warmed up, 0 in degraded mode",
            registry=reg,
            multiprocess_mode="livemin",
        )
        self.cost_model_pace = Gauge(
            "uav_route_cost_model_pace",
            "Wall over planning-thread CPU time of recent plans (above 1: the cores are shared); "
            "the learned planner's predicted decoding times scale with it",
            registry=reg,
            multiprocess_mode="liveall",
        )
        self.pyvrp_uncut_pace = Gauge(
            "uav_route_pyvrp_uncut_pace",
            "Wall time of PyVRP's recent set-ups and exhaustive passes (steps that cannot be cut "
            "short) over the timing model's predictions, at least 1; their predictions scale with it",
            registry=reg,
            multiprocess_mode="liveall",
        )
        self.cost_model_speed = Gauge(
            "uav_route_cost_model_speed",
            "Planning-thread CPU time of recent greedy decodes and Clarke-Wright runs over the "
            "warm-up fit's (below 1: faster than at warm-up); the predicted times scale with it",
            registry=reg,
            multiprocess_mode="liveall",
        )
        self.model_info = Gauge(
            "uav_route_model_info",
            "The serving model (value 1)",
            ["name", "version", "sha256", "planner"],
            registry=reg,
            multiprocess_mode="livemax",
        )

    def set_model(self, model: ModelInfo, planner_kind: str, ready: bool) -> None:
        labels = {
            "name": model.name,
            "version": model.version,
            "sha256": model.sha256 or "",
            "planner": planner_kind,
        }
        self.model_info.labels(**labels).set(1)
        self.ready.set(1 if ready else 0)

    def render(self) -> tuple[bytes, str]:
        """The text exposition; aggregated over worker processes in multiprocess mode."""
        directory = multiprocess_dir()
        if directory is None:
            return generate_latest(self.registry), CONTENT_TYPE_LATEST
        from prometheus_client import multiprocess

        registry = CollectorRegistry()
        multiprocess.MultiProcessCollector(registry, path=directory)
        return generate_latest(registry), CONTENT_TYPE_LATEST

    def close(self) -> None:
        """Mark this worker dead for the multiprocess `live*` gauges."""
        if multiprocess_dir() is not None:
            from prometheus_client import multiprocess

            multiprocess.mark_process_dead(os.getpid())


class RouteMetricsMiddleware:
    """Pure ASGI middleware timing POST /route: duration by strategy and status, in-flight gauge.

    The handler leaves the chosen strategy in the request state (`scope["state"]["strategy"]`).
    """

    def __init__(self, app, metrics: Metrics, path: str = "/route"):
        self.app = app
        self.metrics = metrics
        self.path = path

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope.get("path") != self.path or scope.get("method") != "POST":
            await self.app(scope, receive, send)
            return
        state = scope.setdefault("state", {})
        status = {"code": 500}

        async def send_wrapper(message):
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
            await send(message)

        start = time.perf_counter()
        state["arrived"] = start  # the request's budget starts here (service.api.routes.post_route)
        self.metrics.in_flight.inc()
        try:
            await self.app(scope, receive, send_wrapper)
        finally:
            self.metrics.in_flight.dec()
            strategy = strategy_label(state.get("strategy", "none"))
            self.metrics.request_duration.labels(strategy=strategy, status=str(status["code"])).observe(
                time.perf_counter() - start
            )
