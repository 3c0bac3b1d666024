# uav-route serving image: `pip install .[serve]` only (no torch), non-root, one worker.
#   docker build -t uav-route .
#   docker run -p 8000:8000 uav-route
# Settings are UAV_ROUTE_* environment variables (README); scale with replicas, not workers.
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS build
# Optional, build stage only: a package mirror, and a CA bundle for TLS-intercepting proxies.
ARG PIP_INDEX_URL
ARG PIP_CERT
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONDONTWRITEBYTECODE=1
WORKDIR /src
COPY pyproject.toml README.md ./
COPY service ./service
RUN python3 -m venv /opt/uav-route \
    && /opt/uav-route/bin/pip install --no-compile ".[serve]" \
    && /opt/uav-route/bin/python -c "import service.api.app" \
    && ! /opt/uav-route/bin/python -c "import torch" 2>/dev/null
# Only the model files serving reads (the manifest, the ONNX pair, what the manifest lists); the
# export's training leftovers stay out (service/api/model_files.py; .dockerignore keeps most out
# of the build context already).
COPY checkpoints ./checkpoints
RUN /opt/uav-route/bin/python -m service.api.model_files checkpoints /opt/uav-route-model
# Bytecode for the modules a server start imports, written by one real start-up (the model loaded
# and warmed up); the rest of the install stays uncompiled. Measured: import service.api.app 3.8 s
# from source against 1.5 s with bytecode on a busy 2-vCPU machine; the serving user cannot write it.
RUN cd / && PYTHONDONTWRITEBYTECODE= /opt/uav-route/bin/python -c "import uvicorn, uvicorn.main, \
service.api.app, service.formats; from service.api.planning import load_planner; \
from service.api.settings import Settings; load_planner(Settings(model_dir='/opt/uav-route-model'))"

FROM ${BASE_IMAGE}
RUN groupadd --system --gid 10001 uavroute \
    && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
        --shell /usr/sbin/nologin uavroute
COPY --from=build /opt/uav-route /opt/uav-route
COPY --from=build /opt/uav-route-model /opt/uav-route-model
ENV PATH=/opt/uav-route/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    UAV_ROUTE_HOST=0.0.0.0 \
    UAV_ROUTE_PORT=8000 \
    UAV_ROUTE_WORKERS=1 \
    UAV_ROUTE_MODEL_DIR=/opt/uav-route-model
USER 10001:10001
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
    CMD ["python3", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('UAV_ROUTE_PORT', '8000'), timeout=2)"]
CMD ["uav-route", "serve"]
