"""Rules of the source tree: one definition of each shared helper (the others import it), no code nothing calls,
no function over 80 lines."""
import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]


# The packages whose functions are held to 80 lines here; the scenario runner's split is another change's.
SHORT_FUNCTION_PACKAGES = ("quartercar_analysis", "quartercar_common", "quartercar_controller", "quartercar_foxglove",
                           "quartercar_plant", "quartercar_ros2cli")
MAX_FUNCTION_LINES = 80


def modules(packages=("*",)):
    """(path, syntax tree) of every module of src/'s packages, tests left out."""
    for package in packages:
        for path in sorted(SRC.glob(f"{package}/*/**/*.py")):
            if "test" not in path.relative_to(SRC).parts[1:]:
                yield path, ast.parse(path.read_text(encoding="utf-8"))


def definitions(name: str) -> list[str]:
    """Where a function, method or module-level variable `name` is defined in src/ (not in tests)."""
    found = []
    for path, tree in modules():
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == name:
                found.append(f"{path.relative_to(SRC)}:{node.lineno}")
            elif isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
                found.append(f"{path.relative_to(SRC)}:{node.lineno}")
    return found


@pytest.mark.parametrize("name,home", [("latched_qos", "quartercar_common/quartercar_common/contract.py"),
                                       ("__version__", "quartercar_common/quartercar_common/__init__.py")])
def test_one_definition_of(name, home):
    assert [where.partition(":")[0] for where in definitions(name)] == [home]


@pytest.mark.parametrize("name", ["tire_spring_force", "corner_acceleration", "tire_spring_forces"])
def test_no_dead_code(name):
    assert definitions(name) == []


def test_no_function_over_80_lines():
    long = [f"{path.relative_to(SRC)}:{node.lineno} {node.name}, {node.end_lineno - node.lineno + 1} lines"
            for path, tree in modules(SHORT_FUNCTION_PACKAGES) for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert long == []
