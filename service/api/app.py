"""The app factory: `create_app(settings)`; the lifespan loads and warms up the planner once.

uvicorn --factory service.api.app:create_app      # or: uav-route serve
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import anyio
import anyio.to_thread
from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from service import __version__
from service.api.docs import docs_urls, install_docs
from service.api.errors import install_handlers
from service.api.fleet_schemas import FleetResponse
from service.api.metrics import Metrics, RouteMetricsMiddleware
from service.api.planning import load_planner
from service.api.routes import router
from service.api.schemas import QgcPlan, RouteRequest, RouteResponse
from service.api.settings import Settings
from service.api.web import router as web_router

log = logging.getLogger("uav_route")

DESCRIPTION = """\
Online routing for battery-powered rotary-wing UAVs that recharge wirelessly at their base.
POST a base, task points, UAV and charger to `/route`; get a feasible route with per-leg
state of charge and hover-charging times (docs/API.md, docs/PROBLEM.md).
Index convention: 0 is the base station, i is `points[i-1]`.
Every refusal is a JSON `ErrorBody` naming the field and the point indices.
"""


def build_openapi(app: FastAPI) -> dict[str, Any]:
    """FastAPI's schema plus RouteRequest, whose body the handler parses itself (strict JSON), and
    the /route 200 bodies (RouteResponse or QgcPlan), which the handler renders itself."""
    if app.openapi_schema:
        return app.openapi_schema
    schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    request_schema = RouteRequest.model_json_schema(ref_template="#/components/schemas/{model}")
    components.update(request_schema.pop("$defs", {}))
    components["RouteRequest"] = request_schema
    for model in (RouteResponse, QgcPlan, FleetResponse):  # the 200 bodies of /route (a oneOf)
        response_schema = model.model_json_schema(
            ref_template="#/components/schemas/{model}", mode="serialization"
        )
        components.update(response_schema.pop("$defs", {}))
        components[model.__name__] = response_schema
    schema["components"]["schemas"] = dict(sorted(components.items()))
    # The API key is optional: only a server configured with one asks for it (401 without it), so
    # the spec offers "no credentials" beside the bearer scheme instead of requiring the header.
    route = schema.get("paths", {}).get("/route", {}).get("post")
    if route is not None and route.get("security"):
        route["security"] = [{}, *(s for s in route["security"] if s)]
    app.openapi_schema = schema
    return schema


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new app with its own settings, metrics registry and planner (loaded in the lifespan)."""
    settings = settings or Settings()
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        try:
            state = await anyio.to_thread.run_sync(load_planner, settings)
        except Exception as err:
            log.error("%s", err)
            raise
        app.state.planner = state
        app.state.limiter = anyio.CapacityLimiter(settings.planning_concurrency)
        metrics.set_model(state.model, state.kind, state.ready)
        log.info(
            "planner %s ready=%s model=%s concurrency=%d",
            state.kind,
            state.ready,
            state.model.name,
            settings.planning_concurrency,
        )
        try:
            yield
        finally:
            app.state.planner = None
            metrics.close()

    app = FastAPI(
        title="uav-route", version=__version__, description=DESCRIPTION, lifespan=lifespan, **docs_urls()
    )
    app.state.settings = settings
    app.state.metrics = metrics
    app.state.api_key = settings.read_api_key()
    app.state.planner = None
    install_handlers(app)
    app.include_router(router)
    app.include_router(web_router)
    if app.docs_url is None:  # the offline assets are installed: serve /docs and /redoc from them
        install_docs(app)
    app.add_middleware(RouteMetricsMiddleware, metrics=metrics)
    app.openapi = lambda: build_openapi(app)  # type: ignore[method-assign]
    return app
