"""The `uav-route` command: solve, serve, train, export, average, select, bench."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def _read_request(path: str) -> dict[str, Any]:
    if path == "-":
        return json.loads(sys.stdin.read())
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


def _format_error(err: Exception) -> str:
    from pydantic import ValidationError

    if isinstance(err, ValidationError):
        first = err.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        return f"invalid request: {where}: {first['msg']} ({err.error_count()} error(s))"
    return f"invalid request: {err}"


# What a solver needs beyond the core install, for the message when it is missing.
SOLVER_EXTRAS = {"model": "serve", "pyvrp": "serve", "ortools": "bench"}


def cmd_solve(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from service.api.solve import ModelNotServedError
    from service.core.instance import InstanceError
    from service.inference.onnx_policy import ModelLoadError

    try:
        payload = _read_request(args.request)
        if args.solver == "model":
            from service.api.solve import solve_with_model

            body = solve_with_model(
                payload,
                decoding=args.decoding,
                budget_ms=args.time_limit_ms,
                samples=args.samples,
                beam_width=args.beam_width,
                refine=args.refine,
            )
        else:
            from service.api.solve import solve_classical

            body = solve_classical(payload, args.solver, args.time_limit_ms)
        content = render_output(args.format, payload, body, args.uav_id)
    except (OSError, json.JSONDecodeError, ValidationError, InstanceError, ValueError) as err:
        print(_format_error(err).replace("\n", " "), file=sys.stderr)
        return 2
    except ImportError as err:
        extra = SOLVER_EXTRAS.get(args.solver, "serve")
        print(
            f"uav-route solve --solver {args.solver} needs the {extra!r} install "
            f"(pip install -e '.[{extra}]'): {err}",
            file=sys.stderr,
        )
        return 2
    except ModelLoadError as err:
        print(f"cannot use the model: {err}", file=sys.stderr)
        return 3
    except ModelNotServedError as err:
        print(f"cannot use the model: {err}", file=sys.stderr)
        return 3
    sys.stdout.write(content if content.endswith("\n") else content + "\n")
    return 0


def render_output(fmt: str, payload: dict[str, Any], body: dict[str, Any], uav_id: str | None = None) -> str:
    """The response body as text in `fmt` (service.formats: json, geojson, plan, wpl); of a fleet,
    plan and wpl are UAV `uav_id`'s mission."""
    if fmt == "json":
        return json.dumps(body)
    from service.api.convert import request_to_instance
    from service.api.schemas import RouteRequest
    from service.formats import render

    request = RouteRequest.model_validate(payload)
    if request.uavs is not None:  # a fleet (PROBLEM.md section 7)
        from service.api.fleet import fleet_export

        content = fleet_export(fmt, request, body, uav_id)
        return content if isinstance(content, str) else json.dumps(content, indent=2)
    parsed = request_to_instance(request)
    content, _ = render(fmt, body, parsed.instance, parsed.frame)
    return content if isinstance(content, str) else json.dumps(content, indent=2)


def serve_settings(args: argparse.Namespace):
    """Settings from UAV_ROUTE_* variables, overridden by the flags given on the command line."""
    from service.api.settings import Settings

    flags = {
        "host": args.host,
        "port": args.port,
        "model_dir": args.model_dir,
        "workers": args.workers,
        "threads": args.threads,
        "degraded_ok": True if args.degraded_ok else None,
    }
    return Settings(**{name: value for name, value in flags.items() if value is not None})


def cmd_serve(args: argparse.Namespace) -> int:
    """Run the HTTP service with uvicorn; one worker by default (scale with containers)."""
    import logging
    import os
    import signal
    import tempfile

    import uvicorn
    from pydantic import ValidationError

    try:
        settings = serve_settings(args)
    except (ValidationError, ValueError) as err:
        print(f"invalid settings: {err}".replace("\n", " "), file=sys.stderr)
        return 2
    logging.basicConfig(
        level=settings.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    common = {
        "host": settings.host,
        "port": settings.port,
        "log_level": settings.log_level,
        "timeout_graceful_shutdown": settings.shutdown_timeout_s,
    }
    # uvicorn finishes the in-flight requests on SIGTERM, then re-raises the signal; a graceful
    # stop is a success, so the process exits 0 instead of dying from that re-raised signal.
    signal.signal(signal.SIGTERM, lambda signum, frame: None)
    if settings.workers == 1:
        from service.api.app import create_app

        uvicorn.run(create_app(settings), **common)
        return 0
    # Several workers each build their app from the environment; metrics aggregate over them.
    for name, value in settings.model_dump(exclude_none=True).items():
        if name not in ("api_key",):
            os.environ[f"UAV_ROUTE_{name.upper()}"] = str(value)
    if settings.api_key is not None:
        os.environ["UAV_ROUTE_API_KEY"] = settings.api_key.get_secret_value()
    if not os.environ.get("PROMETHEUS_MULTIPROC_DIR"):
        os.environ["PROMETHEUS_MULTIPROC_DIR"] = tempfile.mkdtemp(prefix="uav-route-metrics-")
    uvicorn.run("service.api.app:create_app", factory=True, workers=settings.workers, **common)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uav-route", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (_, help_text) in PASS_THROUGH.items():
        sub.add_parser(name, help=help_text, add_help=False)
    p_solve = sub.add_parser("solve", help="solve a request JSON (path or -) and print the response")
    p_solve.add_argument("request")
    from service.api.solve import model_available

    p_solve.add_argument(
        "--solver",
        default="model" if model_available() else "cw",
        choices=["model", "cw", "ortools", "pyvrp"],
        help="model (the default when a checkpoint exists) or a classical solver",
    )
    p_solve.add_argument("--time-limit-ms", type=float, default=None, help="overrides latency_budget_ms")
    p_solve.add_argument("--decoding", choices=["auto", "greedy", "sample", "beam", "multistart"])
    p_solve.add_argument("--samples", type=int, default=None)
    p_solve.add_argument("--beam-width", type=int, default=None)
    p_solve.add_argument("--refine", action=argparse.BooleanOptionalAction, default=None)
    p_solve.add_argument(
        "--format",
        default="json",
        choices=["json", "geojson", "plan", "wpl"],
        help="output: the JSON response (default), GeoJSON, QGroundControl .plan or QGC WPL 110 waypoints",
    )
    p_solve.add_argument(
        "--uav-id", default=None, help="a fleet request's plan or wpl: the UAV whose mission it is"
    )
    p_solve.set_defaults(func=cmd_solve)
    p_serve = sub.add_parser("serve", help="run the HTTP service (settings: UAV_ROUTE_* variables)")
    p_serve.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    p_serve.add_argument("--port", type=int, default=None, help="port (default 8000)")
    p_serve.add_argument("--model-dir", default=None, help="exported model directory (default checkpoints/)")
    p_serve.add_argument("--workers", type=int, default=None, help="worker processes (default 1)")
    p_serve.add_argument("--threads", type=int, default=None, help="inference threads per worker (default 1)")
    p_serve.add_argument(
        "--degraded-ok", action="store_true", help="serve Clarke-Wright routes if the model cannot be loaded"
    )
    p_serve.set_defaults(func=cmd_serve)
    add_bench_parser(sub)
    return parser


def add_bench_parser(sub) -> None:
    """`uav-route bench`: flags and suites live in benchmarks.cli (the `bench` install)."""
    try:
        from benchmarks.cli import __doc__ as bench_doc
        from benchmarks.cli import add_arguments
    except ImportError:
        bench_doc, add_arguments = "the benchmarks package is not installed", None
    p_bench = sub.add_parser(
        "bench",
        help="benchmark the policy against classical solvers on seeded instances",
        description=bench_doc,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    if add_arguments is not None:
        add_arguments(p_bench)
    p_bench.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    from benchmarks.cli import run

    return run(args)


# The trainer owns its flags (`uav-route train --help`); these need the `train` install (torch).
PASS_THROUGH = {
    "train": ("model_export.train", "train the policy (REINFORCE; resumable; runs under torchrun)"),
    "export": ("model_export.export", "export a trained policy to ONNX with its manifest"),
    "average": ("model_export.average", "average the policy weights of a run's last checkpoints"),
    "select": ("model_export.selection", "choose between trainer checkpoints by the held-out rule"),
    "label": ("model_export.label", "solve seeded training instances with PyVRP into label shards"),
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in PASS_THROUGH:
        module_name = PASS_THROUGH[argv[0]][0]
        try:
            module = __import__(module_name, fromlist=["main"])
        except ImportError as err:
            print(
                f"uav-route {argv[0]} needs the training install (pip install -e '.[train]'): {err}",
                file=sys.stderr,
            )
            return 2
        return int(module.main(argv[1:]) or 0)
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
