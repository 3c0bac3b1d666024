"""CI installs every system tool a test skips without, and the README names those tests."""

from __future__ import annotations

import re

from api_support import REPO

CI = (REPO / ".ci" / "run").read_text(encoding="utf-8")
README = (REPO / "README.md").read_text(encoding="utf-8")


def tools_tests_need() -> dict[str, set[str]]:
    """{tool: test files} for every `shutil.which("tool")` in tests/."""
    found: dict[str, set[str]] = {}
    for path in sorted((REPO / "tests").glob("test_*.py")):
        if path.name == "test_ci.py":
            continue
        for tool in re.findall(r"shutil\.which\(\"([\w.-]+)\"\)", path.read_text(encoding="utf-8")):
            found.setdefault(tool, set()).add(path.name)
    return found


def test_the_tests_need_chromium_and_promtool():
    assert {"chromium", "promtool"} <= set(tools_tests_need())


def test_ci_installs_every_tool_a_test_skips_without():
    for tool in tools_tests_need():
        assert re.search(rf"^install_tool {re.escape(tool)} \S", CI, re.M), f".ci/run does not install {tool}"
    assert "install_tool promtool prometheus" in CI  # Debian's package for promtool


def test_the_readme_names_the_tests_that_skip_without_a_tool():
    for tool, files in tools_tests_need().items():
        assert tool.lower() in README.lower(), tool
        for name in files:
            assert f"tests/{name}" in README, (tool, name)
