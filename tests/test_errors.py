"""Every error a caller can meet is declared: the library's ``raise`` statements, read with ast.

An exception raised by the library (saropt/, formulations/, solvers/) is one of

- a subclass of :class:`saropt.InputError` (bad input, named), :class:`saropt.SolverError`
  (a backend's declared failure) or :class:`saropt.errors.InternalError` (a bug);
- a built-in of :data:`BUILTINS`, each with the reason it is the right one;
- a ``ValueError`` raised inside a pydantic validator, which pydantic reports as a
  ``ValidationError`` and the loaders turn into an :class:`InputError` naming the key.

A bare ``raise`` and ``raise exc`` of a caught exception pass the error on unchanged; a
raise inside a ``try`` whose handler catches that class is the function's own control
flow, and a private class (``_Name``) is caught by its own module: neither reaches a caller.
"""

from __future__ import annotations

import ast
import builtins
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LIBRARY = ("saropt", "formulations", "solvers")
DECLARED = {"InputError", "SolverError", "InternalError"}

BUILTINS = {
    "TypeError": "a wrong argument type, reported as Python's own functions report it",
    "NotImplementedError": "a hook a subclass must implement",
    "KeyboardInterrupt": "SIGTERM is handled as an interruption (exit 143 on the command line)",
    "OSError": "a file-system failure, re-raised with the path it concerns (exit 2 on the "
               "command line)",
    "ImportError": "an optional library is missing; the message names the install line",
}
# built-ins that only fit one protocol method: (exception, method names)
PROTOCOL = {
    "AttributeError": {"__getattr__"},
    "KeyError": {"__getitem__", "terms"},
}
VALIDATOR_DECORATORS = {"field_validator", "model_validator", "validator", "root_validator"}
VALIDATOR_WRAPPERS = {"AfterValidator", "BeforeValidator", "PlainValidator", "WrapValidator"}
VALIDATOR_ERRORS = {"ValueError", "AssertionError", "CrossCheckError"}

# Files other work still converts: each entry names the file and what it still raises.
# This list must be empty; an entry whose file is clean fails test_pending_is_current.
PENDING: dict[str, str] = {}


def library_files() -> list[Path]:
    return sorted(p for d in LIBRARY for p in (ROOT / d).rglob("*.py"))


def class_bases() -> dict[str, list[str]]:
    """Every class the library defines: name -> the names of its bases."""
    out: dict[str, list[str]] = {}
    for path in library_files():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                out[node.name] = [_name(b) for b in node.bases]
    return out


def _name(node: ast.AST) -> str:
    if isinstance(node, ast.Call):
        node = node.func
    if isinstance(node, ast.Attribute):
        return node.attr
    return node.id if isinstance(node, ast.Name) else ""


def roots(name: str, bases: dict[str, list[str]], seen: frozenset = frozenset()) -> set[str]:
    """The declared classes and built-ins ``name`` derives from, nearest first."""
    if name in DECLARED or name in seen:
        return {name}
    if name not in bases:
        return {name}
    found: set[str] = set()
    for base in bases[name]:
        found |= roots(base, bases, seen | {name})
    return found


def _validators(tree: ast.Module) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if any(_name(d) in VALIDATOR_DECORATORS for d in node.decorator_list):
                names.add(node.name)
        elif isinstance(node, ast.Call) and _name(node) in VALIDATOR_WRAPPERS:
            names |= {_name(a) for a in node.args}
    return names


def raises(path: Path) -> list[tuple[int, str, str]]:
    """``(line, exception class name, enclosing function)`` of every ``raise X`` / ``raise X(...)``
    of a class in ``path`` (a bare ``raise``, ``raise caught`` and a raise inside a ``try``
    that catches its class by name left out)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []

    def visit(node: ast.AST, func: str, caught: frozenset) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(child, child.name, frozenset())
                continue
            if isinstance(child, ast.Try):
                names = {n for h in child.handlers if h.type is not None
                         for n in (_name(e) for e in (h.type.elts if isinstance(h.type, ast.Tuple)
                                                      else [h.type]))}
                for stmt in child.body:
                    visit_one(stmt, func, caught | names)
                for part in (*child.handlers, *child.orelse, *child.finalbody):
                    visit_one(part, func, caught)
                continue
            visit_one(child, func, caught)

    def visit_one(child: ast.AST, func: str, caught: frozenset) -> None:
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
            visit(child, child.name, frozenset())
            return
        if isinstance(child, ast.Raise) and child.exc is not None:
            name = _name(child.exc)
            if (isinstance(child.exc, ast.Call) or name[:1].isupper()) and name not in caught:
                out.append((child.lineno, name, func))
        visit(child, func, caught)

    visit(tree, "", frozenset())
    return out


def undeclared(path: Path, bases: dict[str, list[str]]) -> list[str]:
    """Every raise of ``path`` that is not declared (see the module docstring)."""
    validators = _validators(ast.parse(path.read_text(encoding="utf-8")))
    bad = []
    for line, name, func in raises(path):
        if name.startswith("_"):
            continue
        found = roots(name, bases)
        if found & DECLARED or found & set(BUILTINS):
            continue
        if func in validators and found & VALIDATOR_ERRORS:
            continue
        if any(func in PROTOCOL.get(r, ()) for r in found):
            continue
        if not all(hasattr(builtins, r) or r in bases for r in found):
            continue  # a library's own exception class, raised by name
        bad.append(f"{path.relative_to(ROOT)}:{line}: {name} in {func or 'module'} "
                   f"(derives from {', '.join(sorted(found))})")
    return bad


BASES = class_bases()


def test_the_walk_sees_the_raises():
    assert {"InputError", "SolverError", "InternalError"} <= set(BASES)
    assert roots("SolverOptionError", BASES) == {"InputError"}
    assert roots("InvalidBound", BASES) == {"SolverError"}
    base = raises(ROOT / "solvers" / "base.py")
    assert any(name == "TypeError" and func == "solve" for _, name, func in base)


@pytest.mark.parametrize("path", library_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_raise_is_declared(path):
    if str(path.relative_to(ROOT)) in PENDING:
        pytest.xfail(f"pending: {PENDING[str(path.relative_to(ROOT))]}")
    assert undeclared(path, BASES) == []


def test_pending_is_current():
    """An entry of PENDING is a file that exists and still raises an undeclared error."""
    stale = [f for f in PENDING if not (ROOT / f).is_file() or not undeclared(ROOT / f, BASES)]
    assert stale == [], f"remove from PENDING: {stale}"


def test_the_registry_lets_a_backends_own_error_propagate():
    """A bad option is an InputError naming it; a backend's own ValueError is a bug and
    reaches the caller as it was raised."""
    from saropt.errors import InputError
    from saropt.registry import make_solver
    from saropt.solvers.base import SolverOptionError
    from saropt.solvers.warm import WarmStartSolver

    class Broken(WarmStartSolver):
        name = "broken"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            raise ValueError("a bug in the backend")

    with pytest.raises(SolverOptionError, match=r"supervisor\.solver_options\.nope: unknown"):
        make_solver("local", {"nope": 1})
    with pytest.raises(InputError, match="supervisor.budget"):
        make_solver("local", {"budget": "small"})
    with pytest.raises(ValueError, match="a bug in the backend") as caught:
        make_solver(Broken)
    assert not isinstance(caught.value, InputError)
