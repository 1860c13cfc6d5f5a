"""Rules of the source tree: one definition of each shared helper (the others import it), no code nothing calls,
no function over 80 lines."""
import ast
import functools
import io
import re
import subprocess
import tokenize
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]


MAX_FUNCTION_LINES = 80


def modules(packages=("*",)):
    """(path, syntax tree) of every module of src/'s packages, tests left out."""
    for package in packages:
        yield from _parsed(package)


@functools.cache  # the tree does not change during a test session; each rule reads it
def _parsed(package: str) -> tuple:
    paths = sorted(SRC.glob(f"{package}/*/**/*.py"))
    return tuple((path, ast.parse(path.read_text(encoding="utf-8"))) for path in paths
                 if "test" not in path.relative_to(SRC).parts[1:])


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
            for path, tree in modules() for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert long == []


# A figure measured on some machine, in a comment or docstring: "~N µs here", "about N us each", "N steps/s".
MEASUREMENT = re.compile(r"((~|≈|\babout )\s?\d[\d,.]*\s?(µs|us|ns|ms|s|%|x)(?![\w/])"
                         r"|\d[\d,.]*\s?(µs|us|ns|ms)\b[^\n]*\b(here|against)\b|\d[\d,.]*\s?steps/s)")


def comments_and_docstrings(tree_source: str):
    """(line, text) of every comment and every triple-quoted string of a module."""
    for token in tokenize.generate_tokens(io.StringIO(tree_source).readline):
        if token.type == tokenize.COMMENT or (token.type == tokenize.STRING and token.string.endswith(('"""', "'''"))):
            for offset, line in enumerate(token.string.splitlines()):
                yield token.start[0] + offset, line


def test_no_measurements_in_comments():
    found = [f"{path.relative_to(SRC)}:{line}: {text.strip()}"
             for path in sorted(SRC.glob("*/*/**/*.py")) if "test" not in path.relative_to(SRC).parts[1:]
             for line, text in comments_and_docstrings(path.read_text(encoding="utf-8")) if MEASUREMENT.search(text)]
    assert found == []


@pytest.mark.parametrize("path", ["log/latest_build", "src/log/latest_build", "ros2_ws/log/latest"])
def test_colcon_logs_are_ignored(path):
    """colcon writes log/ where it runs: at the root, in src/ (colcon build from there) and in the workspace."""
    root = SRC.parent
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    assert subprocess.run(["git", "-C", str(root), "check-ignore", "-q", path]).returncode == 0
