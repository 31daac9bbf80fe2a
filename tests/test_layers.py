"""The package's import direction: world -> controllers -> formulations -> solvers -> the rest.

Every ``import`` statement (also inside functions) is read from the source with
:mod:`ast`; a module may import only from its own layer or the layers below.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = {"saropt": ROOT / "saropt", "saropt.formulations": ROOT / "formulations",
           "saropt.solvers": ROOT / "solvers"}
LAYERS = (
    ("world", ("saropt.world", "saropt.errors", "saropt.extras")),
    ("controllers", ("saropt.fuzzy", "saropt.planner", "saropt.priority", "saropt.controllers")),
    ("formulations", ("saropt.formulations",)),
    ("solvers", ("saropt.solvers",)),
    ("top", ("saropt",)),
)
SOLVER_LIBRARIES = ("cvxpy", "casadi", "highspy", "pyscipopt", "clarabel")


def layer_of(module: str) -> int:
    best, depth = len(LAYERS) - 1, -1
    for k, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > depth:
                best, depth = k, len(p)
    return best


def modules() -> dict[str, Path]:
    out = {}
    for pkg, root in SOURCES.items():
        for f in root.rglob("*.py"):
            rel = f.relative_to(root).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([pkg, *parts])] = f
    return out


def imports(path: Path, module: str) -> list[tuple[int, str]]:
    """``(line, imported module)`` of every import in ``path``, relative ones resolved."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            found.append((node.lineno, base))
            found += [(node.lineno, f"{base}.{a.name}") for a in node.names
                      if f"{base}.{a.name}" in MODULES]
    return found


MODULES = modules()


def test_the_scan_sees_the_package():
    assert "saropt.world.scenario" in MODULES and "saropt.solvers.base" in MODULES
    assert layer_of("saropt.world.sensor") == 0 and layer_of("saropt.cli") == len(LAYERS) - 1
    assert layer_of("saropt.controllers.cooperative") == 1
    assert layer_of("saropt.solvers.supervisor") == 3


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_import_against_the_flow(module):
    own = layer_of(module)
    bad = [f"line {line}: {target} ({LAYERS[layer_of(target)][0]})"
           for line, target in imports(MODULES[module], module)
           if target.split(".")[0] == "saropt" and layer_of(target) > own]
    assert not bad, f"{module} ({LAYERS[own][0]}) imports from above: {bad}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if layer_of(m) <= 2))
def test_world_controllers_and_formulations_import_no_solver_library(module):
    bad = [f"line {line}: {t}" for line, t in imports(MODULES[module], module)
           if t.split(".")[0] in SOLVER_LIBRARIES]
    assert not bad, f"{module} imports a solver library: {bad}"


def test_backends_do_not_import_each_other():
    from saropt.registry import SOLVERS

    backends = {target.partition(":")[0] for target in SOLVERS._builtins.values()}
    bad = []
    for mod in sorted(backends):
        for line, target in imports(MODULES[mod], mod):
            if target in backends and target != mod:
                bad.append(f"{mod} line {line}: {target}")
    assert not bad, bad


def test_importing_the_scenario_loads_no_solver_or_controller():
    import subprocess
    import sys

    code = ("import sys, saropt.world.scenario; "
            "print(','.join(m for m in sys.modules if m.startswith(('saropt.solvers', "
            "'saropt.controllers', 'saropt.formulations', 'cvxpy', 'casadi', 'highspy'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
