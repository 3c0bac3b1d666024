"""Every `curl` and `uav-route` command in README.md's code blocks works as shown.

The commands are read from the README itself (fenced and indented code blocks, `\\` line
continuations joined) and run with bash against a real `uav-route serve` started here on a free
loopback port with the shipped model (`localhost:8000` becomes that port). Each must exit 0,
and each `curl` runs with `--fail`, so an HTTP status outside 2xx fails it too. Files the
commands write land in a scratch folder with the repo's `examples/` and `.venv/` linked in.
The one command not run as written is the one that starts the server (`uav-route serve`): this
test starts it.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import pytest
from api_support import REPO, live_server

README = REPO / "README.md"
COMMAND = re.compile(r"(^|&&\s*|\|\s*)(\.venv/bin/)?(curl|uav-route)\s")


def code_lines(text: str) -> list[str]:
    """Lines of fenced and indented code blocks, with `\\` continuations joined."""
    blocks: list[list[str]] = [[]]
    fenced = indented = False
    previous_blank = True
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
            blocks.append([])
        elif fenced:
            blocks[-1].append(line.strip())
        elif line.startswith("    ") and (previous_blank or indented):
            indented = True
            blocks[-1].append(line.strip())
        else:
            if indented:
                blocks.append([])
            indented = False
        previous_blank = not line.strip()
    joined: list[str] = []
    for block in blocks:
        pending = ""
        for line in block:
            if line.endswith("\\"):
                pending += line[:-1].strip() + " "
            else:
                joined.append(pending + line)
                pending = ""
    return [line for line in joined if line]


def readme_commands() -> list[str]:
    return [line for line in code_lines(README.read_text(encoding="utf-8")) if COMMAND.search(line)]


def starts_the_server(command: str) -> bool:
    return re.search(r"uav-route serve\b", command) is not None


def test_the_readme_shows_the_commands_this_test_runs():
    commands = readme_commands()
    assert sum(starts_the_server(c) for c in commands) == 1  # the first of the two commands
    curls = [c for c in commands if c.startswith("curl")]
    assert any("format=geojson" in c for c in curls) and any("mission_30_xy" in c for c in curls)
    assert any(c.startswith(".venv/bin/uav-route solve") for c in commands)
    assert all("localhost:8000" in c for c in curls)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with live_server(tmp_path_factory.mktemp("server")) as url:
        yield url


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    for name in ("examples", ".venv"):
        (tmp_path / name).symlink_to(REPO / name)
    return tmp_path


@pytest.mark.parametrize("command", [c for c in readme_commands() if not starts_the_server(c)])
def test_readme_command_works_as_shown(command, server, workdir):
    host = server.removeprefix("http://")
    run = command.replace("localhost:8000", host)
    run = re.sub(r"^curl\s", "curl --fail --show-error ", run)  # HTTP >= 400: exit status 22
    env = {k: v for k, v in os.environ.items() if not k.startswith("UAV_ROUTE_")}
    env["PATH"] = f"{REPO / '.venv' / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = str(REPO)
    result = subprocess.run(
        ["bash", "-c", f"set -o pipefail; {run}"],
        cwd=workdir,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert result.returncode == 0, f"{command}\n-> exit {result.returncode}\n{result.stderr[-2000:]}"
    redirect = re.search(r">\s*(\S+)", command)
    output = (workdir / redirect.group(1)).read_text() if redirect else result.stdout
    assert output.strip(), command
    if redirect is None or redirect.group(1).endswith((".geojson", ".plan", ".json")):
        document = json.loads(output)  # every JSON answer parses
        if "route" in document:  # a route body from the model: no fallback for the mission examples
            assert document["decoding"]["fallback"] is ("request.json" in command), document["decoding"]
