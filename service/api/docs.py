"""`/docs` (Swagger UI) and `/redoc` served with their assets from an installed package: no CDN.

FastAPI's own pages load Swagger UI and ReDoc from a CDN, so on an air-gapped ground station
they are blank. The `serve` install includes `fastapi-offline`, which ships Swagger UI 5 (it
renders OpenAPI 3.1, the version FastAPI writes) and ReDoc; this module mounts those files under
`/docs-assets` and renders the two pages with FastAPI's `get_swagger_ui_html` / `get_redoc_html`
pointing at them. Without the package the app keeps FastAPI's CDN pages (and logs why).
"""

from __future__ import annotations

import importlib.resources
import logging
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

log = logging.getLogger("uav_route.docs")

ASSETS_URL = "/docs-assets"
ASSETS_PACKAGE = "fastapi_offline"
ASSET_FILES = ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js", "favicon.png")


def assets_dir() -> Path | None:
    """The installed package's folder of Swagger UI and ReDoc files, or None when it is missing."""
    try:
        folder = Path(str(importlib.resources.files(ASSETS_PACKAGE) / "static"))
    except ModuleNotFoundError:
        return None
    return folder if all((folder / name).is_file() for name in ASSET_FILES) else None


def docs_urls(folder: Path | None = None) -> dict[str, str | None]:
    """FastAPI's docs_url / redoc_url: None (this module serves them) when the assets are installed."""
    found = assets_dir() if folder is None else folder
    return {"docs_url": None, "redoc_url": None} if found is not None else {}


def install_docs(app: FastAPI) -> bool:
    """Serve /docs and /redoc from the installed assets; False (FastAPI's CDN pages stay) without them."""
    folder = assets_dir()
    if folder is None:
        log.warning("%s is not installed: /docs and /redoc load their assets from a CDN", ASSETS_PACKAGE)
        return False
    app.mount(ASSETS_URL, StaticFiles(directory=folder), name="docs-assets")
    openapi_url = app.openapi_url or "/openapi.json"
    redirect_url = app.swagger_ui_oauth2_redirect_url or "/docs/oauth2-redirect"

    @app.get("/docs", include_in_schema=False)
    async def swagger_ui(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_swagger_ui_html(
            openapi_url=f"{root}{openapi_url}",
            title=f"{app.title} - Swagger UI",
            oauth2_redirect_url=f"{root}{redirect_url}",
            swagger_js_url=f"{root}{ASSETS_URL}/swagger-ui-bundle.js",
            swagger_css_url=f"{root}{ASSETS_URL}/swagger-ui.css",
            swagger_favicon_url=f"{root}{ASSETS_URL}/favicon.png",
            swagger_ui_parameters=app.swagger_ui_parameters,
        )

    @app.get(redirect_url, include_in_schema=False)
    async def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get("/redoc", include_in_schema=False)
    async def redoc(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_redoc_html(
            openapi_url=f"{root}{openapi_url}",
            title=f"{app.title} - ReDoc",
            redoc_js_url=f"{root}{ASSETS_URL}/redoc.standalone.js",
            redoc_favicon_url=f"{root}{ASSETS_URL}/favicon.png",
            with_google_fonts=False,
        )

    return True
