"""The optional parts: the core runs without any extra, and a missing part says how to install it.

The libraries of every extra are hidden from a fresh interpreter by an import hook, which then imports every module of the
library, lists the solvers, solves a short mission and asks for the missing parts.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the test extra installs tomli
    import tomli as tomllib

import pytest

from saropt.extras import EXTRAS, extra_of, install_line, missing_modules

ROOT = Path(__file__).resolve().parent.parent
HIDDEN = sorted({m for mods in EXTRAS.values() for m in mods})
# modules that exist for an extra and import its library at their top
NEEDS_EXTRA = {"saropt.env.parallel", "saropt.env.single", "saropt.env.vector",
               "saropt.env.registration", "saropt.env.kernels", "saropt.env.batch_kernels"}

HIDE = f"""
import importlib.abc, sys
HIDDEN = {HIDDEN!r}
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in HIDDEN:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, Hide())
"""


def run_hidden(body: str, tmp_path: Path) -> subprocess.CompletedProcess:
    script = HIDE + textwrap.dedent(body)
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=tmp_path, timeout=600)


def pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_core_dependencies_hold_no_extra_and_test_installs_every_extra():
    project = pyproject()["project"]
    core = " ".join(project["dependencies"]).lower()
    for lib in ("pyscipopt", "dask", "gymnasium", "pettingzoo", "imageio-ffmpeg"):
        assert lib not in core, lib
    for lib in ("numpy", "scipy", "casadi", "cvxpy", "clarabel", "scikit-fuzzy", "networkx",
                "highspy", "pydantic", "matplotlib", "imageio", "tqdm", "ruamel.yaml"):
        assert lib in core, lib
    extras = project["optional-dependencies"]
    assert set(EXTRAS) | {"all", "test", "bench"} == set(extras)
    assert extras["all"] == [f"saropt[{','.join(sorted(EXTRAS, key=list(EXTRAS).index))}]"]
    test = extras["test"]
    assert "saropt[all]" in test
    assert "pyyaml" not in core  # one YAML library in the core: ruamel.yaml
    assert {"pytest", "hypothesis", "PyYAML", "jsonschema"} <= {r.split(">")[0] for r in test}


def test_install_line_names_the_extra():
    assert install_line(["pyscipopt"]) == 'pip install "saropt[scip]"'
    assert install_line(["distributed", "dask"]) == 'pip install "saropt[dask]"'
    assert install_line(["gymnasium", "imageio_ffmpeg"]) == 'pip install "saropt[env,video]"'
    assert install_line(["somelib"]) == "pip install somelib"
    assert extra_of("dask.distributed") == "dask" and extra_of("numpy") is None
    assert missing_modules(["numpy", "no_such_module_xyz", "no_such.sub"]) == [
        "no_such_module_xyz", "no_such.sub"]


def test_every_module_imports_without_the_extras(tmp_path):
    out = run_hidden(f"""
        import pkgutil, saropt, saropt.formulations, saropt.solvers
        for pkg in (saropt, saropt.formulations, saropt.solvers):
            for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
                if m.name not in {sorted(NEEDS_EXTRA)!r}:
                    __import__(m.name)
        print("imported")
    """, tmp_path)
    assert out.returncode == 0, out.stderr
    assert "imported" in out.stdout


def test_compiled_kernels_without_numba_name_the_extra(tmp_path):
    out = run_hidden("""
        import sys
        from saropt.env.config import EnvConfig
        from saropt.env.core import EnvCore
        from saropt.errors import InputError
        EnvCore(None, EnvConfig(obs_radius=3))           # the numpy step needs no numba
        try:
            EnvCore(None, EnvConfig(obs_radius=3, kernels="numba"))
        except InputError as e:
            print(e)
        print("numba" in sys.modules)
    """, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [
        "EnvConfig.kernels: 'numba' needs numba: pip install \"saropt[fast]\"", "False"]


def solver_rows(text: str) -> list[str]:
    """The rows of ``saropt solvers``, each with its wrapped continuation lines joined."""
    rows: list[str] = []
    for line in text.splitlines():
        if line.startswith(" ") and rows:
            rows[-1] += " " + line.strip()
        else:
            rows.append(line)
    return rows


def test_without_the_extras_solvers_lists_scip_as_not_installed(tmp_path):
    out = run_hidden("""
        from saropt.cli import main
        raise SystemExit(main(["solvers"]))
    """, tmp_path)
    assert out.returncode == 0, out.stderr
    scip = next(row for row in solver_rows(out.stdout) if row.startswith("scip "))
    assert "not installed" in scip and 'pip install "saropt[scip]"' in scip
    milp = next(row for row in solver_rows(out.stdout) if row.startswith("milp "))
    assert "not installed" not in milp and "available" in milp


def test_without_the_extras_a_mission_runs_and_the_missing_parts_say_how_to_install(tmp_path):
    out = run_hidden("""
        import saropt
        from saropt.cli import main
        from saropt.registry import make_solver
        from saropt.solvers.base import SolverUnavailable
        result = saropt.run(None, steps=3, seed=1)
        print("steps", len(result.certainty_percent) - 1)
        try:
            make_solver("scip")
        except SolverUnavailable as exc:
            print("scip:", exc)
        print("dask exit", main(["study", STUDY, "--executor", "dask", "--out", "o"]))
    """.replace("STUDY", repr(str(ROOT / "studies" / "cases" / "case1.yaml"))), tmp_path)
    assert out.returncode == 0, out.stderr
    assert "steps 3" in out.stdout
    assert 'scip: solver: solver \'scip\' needs pyscipopt (not installed): ' \
           'pip install "saropt[scip]"' in out.stdout
    assert "dask exit 2" in out.stdout
    assert 'pip install "saropt[dask]"' in out.stderr and "Traceback" not in out.stderr


@pytest.fixture
def with_part(monkeypatch):
    """A backend whose option ``engine: scip`` needs pyscipopt, with pyscipopt hidden."""
    from saropt.solvers.base import OptionalPart, SolverOptions
    from saropt.solvers.warm import WarmStartSolver

    class EngineOptions(SolverOptions):
        engine: str = "own"

    class WithPart(WarmStartSolver):
        name = "with-part"
        Options = EngineOptions
        optional_parts = (OptionalPart("engine", "scip", ("pyscipopt",)),)

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pyscipopt" else real(name, *a))
    return WithPart


def test_an_optional_part_of_a_backend_is_refused_with_the_install_line(with_part):
    from saropt.solvers.base import SolverUnavailable

    WithPart = with_part
    assert [p.option for p in WithPart.missing_parts()] == ["engine"]
    assert WithPart(engine="own").options.engine == "own"
    with pytest.raises(SolverUnavailable, match=r"supervisor\.solver_options\.engine: 'scip' "
                       r"\(solver 'with-part'\) needs pyscipopt \(not installed\): "
                       r'pip install "saropt\[scip\]"'):
        WithPart(engine="scip")


def test_solvers_lists_a_missing_optional_part_with_its_install_line(with_part):
    from saropt.registry import SOLVERS
    from saropt.solver_info import solver_infos

    WithPart = with_part
    SOLVERS.register("with-part", WithPart)
    try:
        infos = {i.name: i for i in solver_infos()}
    finally:
        SOLVERS.unregister("with-part")
    line = " ".join(infos["with-part"].line().split())
    assert infos["with-part"].available and "available" in line
    assert line.endswith("; not installed: engine='scip' needs pyscipopt: "
                         'pip install "saropt[scip]"')
    assert not infos["scip"].available and infos["scip"].install == 'pip install "saropt[scip]"'
