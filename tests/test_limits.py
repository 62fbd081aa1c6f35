"""The size limits of the code a newcomer reads: no function over MAX_FUNCTION lines and no
class over MAX_CLASS in yadecal/ (docstrings and comments count: they are read too)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAX_FUNCTION = 60
MAX_CLASS = 200


def _definitions():
    for path in sorted((ROOT / "yadecal").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                yield path.relative_to(ROOT), node, node.end_lineno - node.lineno + 1


def test_no_function_is_longer_than_the_limit():
    long = [f"{path}:{node.lineno} {node.name} ({lines} lines)"
            for path, node, lines in _definitions()
            if not isinstance(node, ast.ClassDef) and lines > MAX_FUNCTION]
    assert not long, f"functions over {MAX_FUNCTION} lines: {long}"


def test_no_class_is_longer_than_the_limit():
    long = [f"{path}:{node.lineno} {node.name} ({lines} lines)"
            for path, node, lines in _definitions()
            if isinstance(node, ast.ClassDef) and lines > MAX_CLASS]
    assert not long, f"classes over {MAX_CLASS} lines: {long}"
