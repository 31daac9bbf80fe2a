"""How the solver code is laid out: formulations import no solver library, backends share
code only through modules of their own, and no function in solvers/ grows past 80 lines.

An AST scan of the source files, so a violation is found without importing anything.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from saropt.registry import SOLVERS

ROOT = Path(__file__).resolve().parent.parent
FORMULATIONS = ROOT / "formulations"
SOLVERS_DIR = ROOT / "solvers"
SOLVER_LIBRARIES = {"cvxpy", "casadi", "highspy", "pyscipopt", "clarabel", "gurobipy", "mosek"}
MAX_FUNCTION_LINES = 80


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports (``import a.b`` and ``from a.b import c`` give ``a.b``)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{alias.name}" for alias in node.names)
    return out


def _backend_modules() -> dict[str, str]:
    """Module name -> backend name of every built-in backend."""
    return {target.partition(":")[0]: name for name, target in SOLVERS._builtins.items()}


@pytest.mark.parametrize("path", sorted(FORMULATIONS.glob("*.py")), ids=lambda p: p.name)
def test_formulations_import_no_solver_library_and_no_solver(path: Path) -> None:
    for module in _imports(path):
        top = module.split(".")[0]
        assert top not in SOLVER_LIBRARIES, f"{path.name} imports {module}"
        assert not module.startswith("saropt.solvers"), f"{path.name} imports {module}"


def _backend_files(module: str) -> list[Path]:
    """The source files of a backend: its module, or every module of its package."""
    stem = module.rsplit(".", 1)[1]
    package = SOLVERS_DIR / stem
    return sorted(package.rglob("*.py")) if package.is_dir() else [SOLVERS_DIR / f"{stem}.py"]


def _in(module: str, backends: set[str]) -> bool:
    return any(module == b or module.startswith(b + ".") for b in backends)


def test_backends_do_not_import_each_other() -> None:
    backends = _backend_modules()
    assert len(backends) >= 8
    for module, name in backends.items():
        others = {m for m in backends if m != module}
        for path in _backend_files(module):
            bad = sorted(m for m in _imports(path) if _in(m, others))
            assert not bad, f"backend {name!r} ({path.name}) imports another backend: {bad}"


def test_shared_solver_modules_import_no_backend() -> None:
    backends = set(_backend_modules())
    for path in sorted(SOLVERS_DIR.glob("*.py")):
        module = f"saropt.solvers.{path.stem}"
        if module in backends or path.stem == "supervisor":
            continue
        bad = sorted(m for m in _imports(path) if m in backends or m.rsplit(".", 1)[0] in backends)
        assert not bad, f"shared module {path.name} imports a backend: {bad}"


@pytest.mark.parametrize("path", sorted(SOLVERS_DIR.rglob("*.py")),
                         ids=lambda p: str(p.relative_to(SOLVERS_DIR)))
def test_no_long_functions_in_solvers(path: Path) -> None:
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            assert length <= MAX_FUNCTION_LINES, f"{path.name}: {node.name} has {length} lines"


def test_the_layout_checks_can_fail(tmp_path: Path) -> None:
    """The scan sees the imports it is looking for."""
    bad = tmp_path / "bad.py"
    bad.write_text("import cvxpy as cp\nfrom saropt.solvers.milp_highs import X\n")
    assert {"cvxpy", "saropt.solvers.milp_highs", "saropt.solvers.milp_highs.X"} <= _imports(bad)
