"""No function of the library is longer than 80 lines (its signature, docstring and body)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LIBRARY = ("saropt", "formulations", "solvers")
MAX_LINES = 80

# Functions allowed over the limit: none.  (Work in progress may list a function here for
# a while; test_pending_is_current removes an entry as soon as its function is split.)
PENDING: set[str] = set()


def functions() -> dict[str, int]:
    """``"path::Qualified.name"`` -> lines of every function and method of the library."""
    out = {}
    for root in LIBRARY:
        for path in sorted((ROOT / root).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()

            def visit(node: ast.AST, prefix: str) -> None:
                for child in ast.iter_child_nodes(node):
                    if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                        name = f"{prefix}{child.name}"
                        out[f"{rel}::{name}"] = child.end_lineno - child.lineno + 1
                        visit(child, f"{name}.")
                    elif isinstance(child, ast.ClassDef):
                        visit(child, f"{prefix}{child.name}.")

            visit(ast.parse(path.read_text(encoding="utf-8")), "")
    return out


FUNCTIONS = functions()


def test_the_scan_sees_the_library():
    assert "solvers/base.py::Solver.solve" in FUNCTIONS
    assert "saropt/planner/bnb.py::bnb_best_path" in FUNCTIONS
    assert len(FUNCTIONS) > 500


def test_no_function_over_80_lines():
    over = {name: n for name, n in FUNCTIONS.items() if n > MAX_LINES and name not in PENDING}
    assert over == {}, f"split these functions (lines): {over}"


def test_pending_is_current():
    stale = sorted(name for name in PENDING if FUNCTIONS.get(name, 0) <= MAX_LINES)
    assert stale == [], f"remove from PENDING (no longer over {MAX_LINES} lines): {stale}"
