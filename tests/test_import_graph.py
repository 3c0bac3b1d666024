"""The layers point down: core <- solvers / inference <- planning <- api / formats / cli.

Every import in every file is read from its syntax tree (lazy imports inside functions
included), so a rule cannot be dodged by importing late. Rules:

- `service/core` imports nothing of the project but itself;
- `service/timing`, `service/cancellation.py` and `service/checksum.py` import only the standard
  library and each other;
- `service/solvers` and `service/inference` import `service.core`, `service.timing`,
  `service.cancellation`, `service.solvers` (inference may use solvers) and themselves;
- `service/planning` imports anything below it, never `service.api`, `service.formats`
  or `service.cli`;
- nothing under `service/` imports `model_export` or `benchmarks`, except `service/cli.py`,
  which reaches `benchmarks` only inside its `bench` command's functions (the optional
  install) and names `model_export` modules only as strings for its pass-through commands;
- `model_export` never imports `benchmarks` or `service.api`;
- no import cycles between files.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("service", "model_export", "benchmarks")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_files() -> dict[str, Path]:
    files = {}
    for package in PACKAGES:
        for path in (REPO / package).rglob("*.py"):
            if "results" in path.relative_to(REPO).parts:  # one-off scripts kept with their results
                continue
            files[module_name(path)] = path
    return files


FILES = project_files()


def imports_of(path: Path) -> list[tuple[str, bool]]:
    """(imported project module, inside a function) for every import in the file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: list[tuple[str, bool]] = []
    package = module_name(path).rsplit(".", 1)[0] if path.name != "__init__.py" else module_name(path)

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            nested = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                found.extend((alias.name, in_function) for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - child.level + 1] + [base])
                    base = base.strip(".")
                found.append((base, in_function))
                found.extend((f"{base}.{alias.name}", in_function) for alias in child.names)
            visit(child, nested)

    visit(tree, False)
    return [(name, lazy) for name, lazy in found if name.split(".")[0] in PACKAGES]


def resolve(name: str) -> str | None:
    """The project file an imported name lives in (a module, or the module holding a name)."""
    while name:
        if name in FILES:
            return name
        name = name.rpartition(".")[0]
    return None


def edges() -> dict[str, set[tuple[str, bool]]]:
    graph: dict[str, set[tuple[str, bool]]] = {}
    for name, path in FILES.items():
        targets = set()
        for imported, lazy in imports_of(path):
            target = resolve(imported)
            if target is not None and target != name:
                targets.add((target, lazy))
        graph[name] = targets
    return graph


GRAPH = edges()


def under(module: str, *prefixes: str) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


FOUNDATION = ("service.timing", "service.cancellation", "service.checksum")
BELOW_PLANNING = ("service.core", "service.solvers", "service.inference", *FOUNDATION, "service")
RULES = {  # importer prefix -> prefixes it may import
    "service.core": ("service.core",),
    "service.timing": FOUNDATION,
    "service.cancellation": FOUNDATION,
    "service.solvers": ("service.core", "service.solvers", *FOUNDATION),
    "service.inference": ("service.core", "service.solvers", "service.inference", *FOUNDATION),
    "service.planning": (*BELOW_PLANNING, "service.planning"),
}


def violations_of(importer_prefix: str, allowed: tuple[str, ...]) -> list[str]:
    bad = []
    for module, targets in GRAPH.items():
        if not under(module, importer_prefix):
            continue
        for target, _ in targets:
            # `service` itself (service/__init__.py: the version) is allowed where listed
            if target == "service" and "service" in allowed:
                continue
            if not any(p != "service" and under(target, p) for p in allowed):
                bad.append(f"{module} -> {target}")
    return sorted(bad)


@pytest.mark.parametrize("importer", sorted(RULES))
def test_layers_point_down(importer):
    assert violations_of(importer, RULES[importer]) == []


def test_service_never_imports_the_trainer_or_the_benchmarks():
    bad = []
    for module, targets in GRAPH.items():
        if not under(module, "service"):
            continue
        for target, lazy in targets:
            if under(target, "model_export"):
                bad.append(f"{module} -> {target}")
            if under(target, "benchmarks") and not (module == "service.cli" and lazy):
                bad.append(f"{module} -> {target}")
    assert bad == []


def test_the_trainer_never_imports_the_benchmarks_or_the_api():
    bad = [
        f"{module} -> {target}"
        for module, targets in GRAPH.items()
        if under(module, "model_export")
        for target, _ in targets
        if under(target, "benchmarks", "service.api", "service.formats", "service.cli")
    ]
    assert bad == []


def test_no_import_cycles_between_files():
    graph = {module: {target for target, _ in targets} for module, targets in GRAPH.items()}
    cycles: list[list[str]] = []
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def visit(module: str) -> None:
        state[module] = 1
        stack.append(module)
        for target in sorted(graph.get(module, ())):
            # a package's __init__ re-exporting its own modules is not a cycle between files
            if module == target.rpartition(".")[0] or target == module.rpartition(".")[0]:
                continue
            if state.get(target) == 1:
                cycles.append(stack[stack.index(target) :] + [target])
            elif state.get(target) is None:
                visit(target)
        stack.pop()
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module)
    assert cycles == []


def test_the_checker_sees_lazy_imports(tmp_path, monkeypatch):
    """The rules cannot be dodged by importing inside a function."""
    path = REPO / "service" / "planning" / "options.py"
    lazy = imports_of(path)
    assert all(not name.startswith("service.api") for name, _ in lazy)
    source = "def f():\n    from service.api.schemas import RouteRequest\n    return RouteRequest\n"
    fake = tmp_path / "fake.py"
    fake.write_text(source)
    monkeypatch.setattr("test_import_graph.module_name", lambda p: "service.planning.fake")
    assert ("service.api.schemas", True) in imports_of(fake)
