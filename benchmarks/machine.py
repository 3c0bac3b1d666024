"""What a benchmark run records about where it ran: the machine and the package versions."""

from __future__ import annotations

import contextlib
import platform
import subprocess
from importlib import metadata

VERSIONED = (
    "numpy",
    "onnxruntime",
    "pyvrp",
    "ortools",
    "hygese",
    "pyvroom",
    "alns",
    "fastapi",
    "uvicorn",
    "matplotlib",
)


def machine_description() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True, timeout=5).stdout.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    import os

    return f"{cpu}, {os.cpu_count()} logical CPUs, Python {platform.python_version()}"


def versions() -> str:
    found = []
    for name in VERSIONED:
        with contextlib.suppress(metadata.PackageNotFoundError):
            found.append(f"{name} {metadata.version(name)}")
    return ", ".join(found)
