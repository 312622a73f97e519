"""Package contracts: the numerical core never imports a simulator; the public API resolves;
the modules import each other without a cycle; nothing outside the package reaches code by
editing the import path."""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from pathlib import Path

import pytest

import nac_robot

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(
    ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "nac_robot").rglob("__init__.py")
)

# The numerical core (CONVENTIONS 2): primitives, policies, estimators, learners, testbeds, the
# reward and the file formats.
NUMERICAL_CORE = (
    "nac_robot",
    "nac_robot.primitives",
    "nac_robot.primitives.dmp",
    "nac_robot.primitives.fitting",
    "nac_robot.primitives.timing",
    "nac_robot.policies",
    "nac_robot.policies.exploration",
    "nac_robot.policies.linear_gaussian",
    "nac_robot.estimators",
    "nac_robot.estimators.enac",
    "nac_robot.estimators.lstdq",
    "nac_robot.estimators.steps",
    "nac_robot.estimators.vanilla",
    "nac_robot.learners",
    "nac_robot.learners.actor_critic",
    "nac_robot.learners.cma_es",
    "nac_robot.learners.enac",
    "nac_robot.learners.power",
    "nac_robot.learners.registry",
    "nac_robot.learners.vanilla",
    "nac_robot.testbeds",
    "nac_robot.testbeds.cartpole",
    "nac_robot.testbeds.linear_quadratic",
    "nac_robot.testbeds.motor_toy",
    "nac_robot.storage",
    "nac_robot.swing.reward",
    "nac_robot.swing.config",
)
SIMULATOR_PACKAGES = ("mujoco", "dm_control", "mink", "rerun")


@pytest.mark.parametrize("module", NUMERICAL_CORE)
def test_numerical_core_imports_no_simulator(module: str) -> None:
    code = (
        f"import sys, {module}; "
        f"print(','.join(m for m in {SIMULATOR_PACKAGES!r} if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    ).stdout.strip()
    assert out == "", f"{module} pulls in {out}"


def test_public_api_names_resolve() -> None:
    for name in nac_robot.__all__:
        assert getattr(nac_robot, name) is not None, name


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_has_a_one_line_docstring_and_a_curated_api(package: str) -> None:
    module = importlib.import_module(package)
    doc = (module.__doc__ or "").strip()
    assert doc and doc.endswith(".") and (package == "nac_robot" or "\n" not in doc), package
    assert module.__all__, package
    for name in module.__all__:
        assert getattr(module, name) is not None, f"{package}.{name}"


def test_pyproject_lists_every_package_and_maps_the_assets() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert set(config["packages"]) == {*PACKAGES, "nac_robot.assets"}
    assert config["package-dir"] == {"nac_robot.assets": "assets"}


SYS_PATH_EDIT = re.compile(
    r"\bsys\.path\s*(\.\s*(insert|append|extend|remove|pop|clear)\b|\[|\+?=)",
)


def test_no_script_or_test_edits_the_import_path() -> None:
    """Tests, experiments and benchmarks import the package, and (run as scripts, or by pytest)
    modules beside themselves; shared code lives in the package, not reached through sys.path."""
    edits = [
        f"{path.relative_to(ROOT)}:{n}"
        for folder in ("tests", "experiments", "benchmarks")
        for path in sorted((ROOT / folder).rglob("*.py"))
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if SYS_PATH_EDIT.search(line)
    ]
    assert not edits, f"sys.path edited at {edits}"


# ------------------------------------------------------------------ the module graph
def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted((ROOT / "nac_robot").rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(tree: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    """Every import statement, at module level or inside a function or class, but those of an
    ``if TYPE_CHECKING:`` block (its ``else:`` branch runs, so it counts)."""
    stack: list[ast.AST] = [tree]
    while stack:
        for child in ast.iter_child_nodes(stack.pop()):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                stack.extend(child.orelse)
            elif isinstance(child, ast.Import | ast.ImportFrom):
                yield child
            else:
                stack.append(child)


def _imported_modules(name: str, path: Path) -> dict[str, int]:
    """The modules of nac_robot that module ``name`` imports, each with the line of its first
    import. ``from pkg import x`` imports ``pkg.x`` if that is a module, else ``pkg``."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: dict[str, int] = {}
    for node in _import_nodes(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        else:
            if node.level:
                base = package[: len(package) - node.level + 1]
                source = ".".join([*base, *([node.module] if node.module else [])])
            else:
                source = node.module or ""
            targets = [
                f"{source}.{a.name}" if f"{source}.{a.name}" in MODULES else source
                for a in node.names
            ]
        for target in targets:
            if target in MODULES and target != name:
                found.setdefault(target, node.lineno)
    return found


def _find_cycle(graph: dict[str, dict[str, int]]) -> list[str] | None:
    """One cycle of ``graph`` as the path of its modules (first = last), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(v: str) -> list[str] | None:
        state[v] = 1
        path.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                return [*path[path.index(w) :], w]
            if w not in state and (cycle := visit(w)) is not None:
                return cycle
        path.pop()
        state[v] = 2
        return None

    for v in sorted(graph):
        if v not in state and (cycle := visit(v)) is not None:
            return cycle
    return None


def test_import_graph_finds_the_kinds_of_import():
    graph = {m: _imported_modules(m, p) for m, p in MODULES.items()}
    assert "nac_robot.primitives.dmp" in graph["nac_robot.primitives.fitting"]  # from a import b
    assert "nac_robot.tball.constants" in graph["nac_robot.tball.simulator"]  # from pkg import mod
    assert "nac_robot.learners" in graph["nac_robot"]  # a package's __init__
    assert _find_cycle({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b": 1}, "b": {}, "c": {"a": 1, "b": 1}}) is None


def test_no_import_cycle_between_the_modules_of_the_package():
    graph = {m: _imported_modules(m, p) for m, p in MODULES.items()}
    cycle = _find_cycle(graph)
    if cycle is not None:
        steps = [f"{a} (line {graph[a][b]})" for a, b in zip(cycle, cycle[1:], strict=False)]
        pytest.fail("import cycle: " + " -> ".join([*steps, cycle[-1]]))
