#!/usr/bin/env bash
# Build the serving image without a Docker daemon, run it, and check it end to end:
# POST real requests, re-check each route with uav-route's own evaluator, scrape /metrics.
#
#   bash scripts/container_check.sh
#
# Tools: buildah + podman (Debian packages), chroot isolation, the runc runtime, explicit
# nofile/nproc ulimits. Without a reachable image registry the base image is a Debian
# bookworm rootfs made with debootstrap (python3 is 3.11 there) and imported; set
# BASE_IMAGE=python:3.11-slim to use the Dockerfile's default base where a registry works.
# debootstrap's mirror is the one this machine's apt uses for bookworm (its sources.list or
# sources.list.d/*.list / *.sources); MIRROR=... overrides it.
# Reported: the image's size and its cold start (container start to /healthz and to /readyz 200:
# the model loaded, verified and warmed up); one request must be answered by the model itself.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$(pwd)

IMAGE=${IMAGE:-localhost/uav-route:check}
BASE_IMAGE=${BASE_IMAGE:-}
BASE_TAG=${BASE_TAG:-localhost/uav-route-base:bookworm}
WORK=${WORK:-/var/tmp/uav-route-container}
PORT=${PORT:-18000}
PY=${PYTHON:-$REPO/.venv/bin/python}
SUITE=bookworm
MIRROR=${MIRROR:-}
NAME=uav-route-check-$$
STORAGE=()
[[ -n "${STORAGE_DRIVER:-}" ]] && STORAGE=(--storage-driver "$STORAGE_DRIVER")
# Explicit limits at or below this sandbox's hard limits (runc may not raise them).
ULIMITS=(--ulimit "nofile=${NOFILE:-16384}:${NOFILE:-16384}" --ulimit "nproc=${NPROC:-4096}:${NPROC:-4096}")
mkdir -p "$WORK"

log() { printf '[container_check %s] %s\n' "$(date +%H:%M:%S)" "$*"; }
fail() { log "FAIL: $*"; exit 1; }
cleanup() { podman "${STORAGE[@]}" rm -f "$NAME" >/dev/null 2>&1 || true; }
trap cleanup EXIT

# 1. tools
missing=()
for tool in podman buildah debootstrap runc; do command -v "$tool" >/dev/null || missing+=("$tool"); done
if ((${#missing[@]})); then
    log "installing ${missing[*]} (apt-get)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq podman buildah debootstrap runc >/dev/null
fi
log "$(podman --version), $(buildah --version | cut -d' ' -f1-3), $(runc --version | head -1)"

# The first `deb` source of this machine's apt for $SUITE itself (one-line and deb822 formats).
apt_mirror() {
    python3 - "$1" <<'PYMIRROR'
import glob, os, re, sys
suite = sys.argv[1]
apt = os.path.join(os.environ.get("APT_ROOT", "/"), "etc/apt")  # APT_ROOT: for tests
files = [f"{apt}/sources.list", *sorted(glob.glob(f"{apt}/sources.list.d/*.list"))]
for path in files:
    try:
        lines = open(path, encoding="utf-8").read().splitlines()
    except OSError:
        continue
    for line in lines:
        words = re.sub(r"\[[^]]*\]", " ", line.split("#", 1)[0]).split()
        if len(words) >= 3 and words[0] == "deb" and words[2] == suite:
            print(words[1]); sys.exit(0)
for path in sorted(glob.glob(f"{apt}/sources.list.d/*.sources")):
    try:
        text = open(path, encoding="utf-8").read()
    except OSError:
        continue
    for stanza in re.split(r"\n\s*\n", text):
        fields = {}
        for line in stanza.splitlines():
            if ":" in line and not line.lstrip().startswith("#"):
                key, value = line.split(":", 1)
                fields[key.strip().lower()] = value.split()
        if "deb" in fields.get("types", []) and suite in fields.get("suites", []) \
                and fields.get("enabled", ["yes"])[0].lower() != "no" and fields.get("uris"):
            print(fields["uris"][0]); sys.exit(0)
sys.exit(1)
PYMIRROR
}

# 2. base image
if [[ -z "$BASE_IMAGE" ]]; then
    BASE_IMAGE=$BASE_TAG
    if podman "${STORAGE[@]}" image exists "$BASE_TAG"; then
        log "base image $BASE_TAG exists"
    else
        rootfs=$WORK/rootfs
        if [[ ! -x $rootfs/usr/bin/python3 ]]; then
            if [[ -z "$MIRROR" ]]; then
                MIRROR=$(apt_mirror "$SUITE") ||
                    fail "no apt source for $SUITE in /etc/apt/sources.list(.d): set MIRROR=<Debian mirror URL>"
            fi
            log "debootstrap $SUITE (minbase + python3, python3-venv) from $MIRROR into $rootfs"
            rm -rf "$rootfs"
            debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates \
                "$SUITE" "$rootfs" "$MIRROR" >"$WORK/debootstrap.log" 2>&1 ||
                { tail -20 "$WORK/debootstrap.log"; fail "debootstrap"; }
        fi
        log "importing $rootfs as $BASE_TAG"
        rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
        tar -C "$rootfs" -c . | podman "${STORAGE[@]}" import --change 'CMD ["python3"]' - "$BASE_TAG" >/dev/null
    fi
fi

# 3. build, from the committed tree (CONTEXT=worktree: from the working tree as it is)
CONTEXT=${CONTEXT:-head}
if [[ "$CONTEXT" == head ]]; then
    rm -rf "$WORK/context" && mkdir -p "$WORK/context"
    git archive HEAD | tar -x -C "$WORK/context"
    cd "$WORK/context"
    log "build context: git HEAD $(git -C "$REPO" rev-parse --short HEAD)"
fi
log "building $IMAGE from Dockerfile (BASE_IMAGE=$BASE_IMAGE)"
start=$(date +%s)
# This host's CA bundle, mounted for the RUN steps only, lets pip through a TLS-intercepting proxy.
CA_BUNDLE=${CA_BUNDLE:-/etc/ssl/certs/ca-certificates.crt}
CA_ARGS=()
[[ -f "$CA_BUNDLE" ]] && CA_ARGS=(--volume "$CA_BUNDLE:/run/host-ca.crt:ro" --build-arg PIP_CERT=/run/host-ca.crt)
buildah "${STORAGE[@]}" bud --isolation chroot --runtime runc --format docker "${ULIMITS[@]}" "${CA_ARGS[@]}" \
    --build-arg "BASE_IMAGE=$BASE_IMAGE" -t "$IMAGE" -f Dockerfile . >"$WORK/build.log" 2>&1 ||
    { tail -40 "$WORK/build.log"; fail "image build (log: $WORK/build.log)"; }
IMAGE_MB=$(podman "${STORAGE[@]}" image inspect --format '{{.Size}}' "$IMAGE" | awk '{printf "%.0f", $1/1e6}')
log "built in $(($(date +%s) - start)) s; $IMAGE_MB MB"
user=$(podman "${STORAGE[@]}" image inspect --format '{{.Config.User}}' "$IMAGE")
health=$(podman "${STORAGE[@]}" image inspect --format '{{json .Config.Healthcheck}}' "$IMAGE")
[[ -n "$user" && "$user" != root && "$user" != 0* ]] || fail "image runs as root (User=$user)"
[[ "$health" == *healthz* ]] || fail "no HEALTHCHECK in the image config"
log "image user $user; HEALTHCHECK $(echo "$health" | cut -c1-90)..."
if podman "${STORAGE[@]}" run --rm --runtime runc "${ULIMITS[@]}" --network none --entrypoint python3 "$IMAGE" \
    -c "import torch" >/dev/null 2>&1; then
    fail "torch is importable in the serving image"
fi
log "torch is not installed in the image"
# the model folder holds exactly what serving reads (service/api/model_files.py), no training files
shipped=$(podman "${STORAGE[@]}" run --rm --runtime runc "${ULIMITS[@]}" --network none --entrypoint python3 "$IMAGE" \
    -c "import os; r='/opt/uav-route-model'; print(' '.join(sorted(os.path.relpath(os.path.join(d, f), r) for d, _, fs in os.walk(r) for f in fs)))")
wanted=$(cd "$REPO" && "$PY" -c "from service.api.model_files import serving_files; print(' '.join(sorted(map(str, serving_files('checkpoints')))))")
[[ "$shipped" == "$wanted" ]] || fail "the image's model files ($shipped) are not what serving reads ($wanted)"
log "model files in the image: $shipped"

cd "$REPO"

# 4. run, like `docker run -p 8000:8000 IMAGE` (degraded mode only if no model can be served)
run_container() {
    cleanup
    STARTED_NS=$(date +%s%N)
    if podman "${STORAGE[@]}" run -d --name "$NAME" --runtime runc "${ULIMITS[@]}" \
        -p "127.0.0.1:$PORT:8000" "$@" "$IMAGE" >/dev/null 2>"$WORK/run.err"; then
        NETWORK="-p 127.0.0.1:$PORT:8000"
    else
        log "port publishing unavailable here ($(tail -1 "$WORK/run.err")); using --network host"
        cleanup
        podman "${STORAGE[@]}" run -d --name "$NAME" --runtime runc "${ULIMITS[@]}" --network host \
            -e "UAV_ROUTE_PORT=$PORT" "$@" "$IMAGE" >/dev/null
        NETWORK="--network host"
    fi
}
since_start() { awk -v a="$STARTED_NS" -v b="$(date +%s%N)" 'BEGIN {printf "%.1f", (b - a) / 1e9}'; }
wait_healthy() {
    for _ in $(seq 1 1200); do
        if curl -fsS "http://127.0.0.1:$PORT/healthz" >/dev/null 2>&1; then
            HEALTHY_S=$(since_start)
            return 0
        fi
        [[ "$(podman "${STORAGE[@]}" inspect --format '{{.State.Running}}' "$NAME" 2>/dev/null)" == true ]] || return 1
        sleep 0.1
    done
    return 1
}
wait_ready() {
    for _ in $(seq 1 1200); do
        if [[ "$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$PORT/readyz")" == 200 ]]; then
            READY_S=$(since_start)
            return 0
        fi
        sleep 0.1
    done
    return 1
}
run_container
if ! wait_healthy; then
    podman "${STORAGE[@]}" logs "$NAME" 2>&1 | grep -E "ERROR|cannot start" | head -3 | sed 's/^/    /'
    log "the container did not start with its defaults; retrying with UAV_ROUTE_DEGRADED_OK=true"
    run_container -e UAV_ROUTE_DEGRADED_OK=true
    wait_healthy || { podman "${STORAGE[@]}" logs "$NAME" 2>&1 | tail -20; fail "service never became healthy"; }
fi
READY_S=never
wait_ready || log "/readyz never answered 200 (degraded mode?)"
log "container up ($NETWORK): /healthz $(curl -sS "http://127.0.0.1:$PORT/healthz")"
log "cold start: healthy $HEALTHY_S s, ready $READY_S s after podman run"
log "/readyz HTTP $(curl -s -o "$WORK/readyz.json" -w '%{http_code}' "http://127.0.0.1:$PORT/readyz"): $(cut -c1-200 "$WORK/readyz.json")"
podman "${STORAGE[@]}" exec "$NAME" id | sed 's/^/    inside: /'
if podman "${STORAGE[@]}" healthcheck run "$NAME" >/dev/null 2>&1; then
    log "podman healthcheck run: healthy"
else
    log "podman healthcheck run: not available here (the HEALTHCHECK is in the image config)"
fi

# 5. real requests, each route re-checked with the core evaluator
"$PY" - "$PORT" "$WORK" <<'PYCHECK'
import json, sys, time, urllib.error, urllib.request
from pathlib import Path

import numpy as np

sys.path.insert(0, "tests")
from api_support import check_route_response, example, xy_request  # noqa: E402

port, work = sys.argv[1], Path(sys.argv[2])
url = f"http://127.0.0.1:{port}"


def post(payload, raw=None):
    data = raw if raw is not None else json.dumps(payload).encode()
    req = urllib.request.Request(f"{url}/route", data=data, headers={"Content-Type": "application/json"})
    start = time.perf_counter()
    try:
        with urllib.request.urlopen(req, timeout=30) as resp:
            return resp.status, json.loads(resp.read()), (time.perf_counter() - start) * 1000
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read()), (time.perf_counter() - start) * 1000


rng = np.random.default_rng(7)
model_served = {  # inside the policy's trained range: the model itself must answer
    name: json.loads(Path(name).read_text())
    for name in ("examples/mission_30_xy.json", "examples/mission_120_latlon.json")
}
cases = {
    **model_served,
    "examples/request.json": example(),
    "200 random points, limited charger": xy_request(
        rng.uniform(-6000, 6000, (200, 2)), charger={"max_charge_power_w": 87.6}
    ),
    "1000 random points": xy_request(rng.uniform(-7000, 7000, (1000, 2)), latency_budget_ms=500),
}
for name, payload in cases.items():
    status, body, ms = post(payload)
    assert status == 200, (name, status, body)
    check_route_response(payload, body)
    d = body["decoding"]
    if name in model_served:
        assert d["fallback"] is False and body["model"]["name"] == "uav-route-attention", (name, d, body["model"])
    print(
        f"    POST /route {name}: 200 in {ms:.0f} ms, {len(body['trips'])} trips, "
        f"mission {body['mission_time_s']:.1f} s, strategy {d['strategy']}, fallback {d['fallback']}, "
        f"model {body['model']['name']} -> evaluator: feasible, all figures agree"
    )
(work / "response.json").write_text(json.dumps(post(example())[1], indent=1))
status, body, _ = post(None, raw=b'{"base": {"x": 0, "y": 0}, "points": [{"x": NaN, "y": 1}]}')
assert status == 422 and body["field"] == "points[0].x", body
print(f"    POST /route with NaN: {status} {body['error']!r}")
with urllib.request.urlopen(f"{url}/metrics", timeout=10) as resp:
    text = resp.read().decode()
wanted = [
    "uav_route_request_duration_seconds_count",
    "uav_route_inference_duration_seconds_count",
    "uav_route_instance_points_count",
    "uav_route_rejected_requests_total",
    "uav_route_model_info",
]
for name in wanted:
    assert name in text, name
prefixes = ("uav_route_request_duration_seconds_count", "uav_route_rejected_requests_total", "uav_route_model_info")
lines = [line for line in text.splitlines() if line.startswith(prefixes)]
print("    GET /metrics: 200, " + "; ".join(lines))
PYCHECK
log "OK: image $IMAGE ($IMAGE_MB MB) builds, runs as non-root, is ready $READY_S s after start, serves feasible routes (the model answers the missions) and metrics"
