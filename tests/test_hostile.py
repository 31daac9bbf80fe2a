"""Hostile and careless inputs through the command line: each refused (or handled) as it must be.

Every row of :data:`CASES` names an input or condition, the exit code it must give and
the text its message must contain (the key, flag or path to blame, and where it
matters the reason).  Each runs through ``saropt.cli.main`` under a hang guard of
:data:`GUARD_S` seconds (a SIGALRM that fails the test).  The guard only catches a
hang: it is far above what any case needs on a loaded machine, and no test here
asserts how long anything takes.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import small_scenario

from saropt.cli import main
from saropt.output import write_manifest

GUARD_S = 600


class Hang(BaseException):
    """Raised by the hang guard; a BaseException, so that no ``except OSError`` (TimeoutError
    is one) or ``except Exception`` of the code under test can swallow it."""


@contextmanager
def hang_guard(seconds: int = GUARD_S):
    """Fail (:class:`Hang`) if the block has not returned after ``seconds`` (a hang)."""

    def on_alarm(signum, frame):
        raise Hang(f"still running after {seconds} s: a hang")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def scenario_file(tmp: Path, data, name: str = "s.yaml") -> str:
    p = tmp / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return str(p)


def mutated(**changes) -> Callable[[dict], None]:
    """A mutation of small_scenario(): dotted keys set to values."""

    def apply(d: dict) -> None:
        for dotted, value in changes.items():
            node = d
            parts = dotted.split("__")
            for p in parts[:-1]:
                node = node[int(p)] if p.isdigit() else node.setdefault(p, {})
            node[int(parts[-1]) if parts[-1].isdigit() else parts[-1]] = value

    return apply


def yaml_text(*lines: str, base: dict | None = None) -> str:
    """small_scenario() as YAML, with raw lines appended (they override top-level keys)."""
    data = small_scenario() if base is None else base
    text = yaml.safe_dump(data, sort_keys=False)
    keys = {line.split(":", 1)[0] for line in lines if not line.startswith((" ", "%"))}
    kept = []
    skip = False
    for line in text.splitlines():
        top = not line.startswith((" ", "-"))
        if top:
            skip = line.split(":", 1)[0] in keys
        if not skip:
            kept.append(line)
    head = [line for line in lines if line.startswith("%")]
    body = [line for line in lines if not line.startswith("%")]
    return "\n".join(head + (["---"] if head else []) + kept + body) + "\n"


# --- a tiny stored study, built once, copied by the cases that damage it -----------------------

STUDY = {
    "name": "tiny",
    "base": {"name": "tiny", "grid": {"width": 8, "height": 8}, "obstacles": {"random_count": 3},
             "victims": {"random_count": 2},
             "robots": [{"start": [1, 1], "perception_radius": 2.5, "eta": 0.2}],
             "solver": "local"},
    "seeds": [1, 2], "steps": 5, "controllers": ["selfish", "acs"], "plots": False,
}
RUN = "tiny/selfish/seed001"


@pytest.fixture(scope="module")
def stored_study(tmp_path_factory):
    """A finished tiny study (study file, output folder, compare problems): the template."""
    root = tmp_path_factory.mktemp("hostile-study")
    (root / "study.yaml").write_text(yaml.safe_dump(STUDY, sort_keys=False))
    assert main(["study", str(root / "study.yaml"), "--out", str(root / "out"), "--quiet"]) == 0
    scn = small_scenario(controller="cooperative", solver="local", steps=25)
    scn["supervisor"]["tau_int"] = 0
    f = scenario_file(root, scn, "coop.yaml")
    assert main(["solve", f, "--out", str(root / "run"), "--quiet", "--no-plots",
                 "--dump-problems", str(root / "problems")]) == 0
    assert list((root / "problems").glob("problem_*.npz"))
    return root


def study_copy(tmp: Path, template: Path) -> tuple[Path, Path]:
    """A copy of the stored study: (study file, output folder)."""
    shutil.copy(template / "study.yaml", tmp / "study.yaml")
    shutil.copytree(template / "out", tmp / "out")
    return tmp / "study.yaml", tmp / "out"


def damage_json(tmp, template, file: str, text: str, remanifest: bool = False, cmd: str = "resume"):
    study, out = study_copy(tmp, template)
    (out / RUN / file).write_text(text)
    if remanifest:
        write_manifest(out / RUN)
    if cmd == "report":
        return ["report", str(out), "--quiet"]
    return ["study", str(study), "--out", str(out), "--resume", "--quiet"]


def metrics_with(tmp, template, remanifest=True, cmd="resume", **values):
    m = json.loads((template / "out" / RUN / "metrics.json").read_text())
    m.update(values)
    return damage_json(tmp, template, "metrics.json", json.dumps(m), remanifest, cmd)


def truncated_trajectories(tmp, template, cmd="resume"):
    study, out = study_copy(tmp, template)
    p = out / RUN / "trajectories.csv"
    lines = p.read_text().splitlines()
    p.write_text("\n".join(lines[: len(lines) // 2]) + "\n")
    write_manifest(out / RUN)
    if cmd == "report":
        return ["report", str(out), "--quiet"]
    return ["study", str(study), "--out", str(out), "--resume", "--quiet"]


def truncated_problem(tmp, template):
    src = sorted((template / "problems").glob("problem_*.npz"))[0]
    (tmp / "probs").mkdir()
    data = src.read_bytes()
    (tmp / "probs" / src.name).write_bytes(data[: len(data) // 2])
    return ["compare", str(tmp / "probs"), "--solvers", "local", "--out", str(tmp / "c.csv")]


# --- the table -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One hostile input: how to build the argv, the exit code, what the message must name."""

    id: str
    argv: Callable[[Path, Path], list[str]]
    code: int
    needles: tuple[str, ...]


def validate(data_or_text) -> Callable[[Path, Path], list[str]]:
    def build(tmp, template):
        if callable(data_or_text):
            d = small_scenario()
            data_or_text(d)
            return ["validate", scenario_file(tmp, d)]
        return ["validate", scenario_file(tmp, data_or_text)]
    return build


def solve(*flags: str, data=None) -> Callable[[Path, Path], list[str]]:
    def build(tmp, template):
        d = small_scenario()
        if data is not None:
            data(d)
        f = scenario_file(tmp, d)
        return ["solve", f, "--quiet", "--no-plots",
                *[x.replace("{tmp}", str(tmp)) for x in flags]]
    return build


def fifo(tmp, template):
    os.mkfifo(tmp / "pipe.yaml")
    return ["validate", str(tmp / "pipe.yaml")]


def big_file(tmp, template):
    p = tmp / "big.yaml"
    robots = "".join(f"  - {{start: [{i % 10}, {i % 8}], perception_radius: 3, eta: 0.1}}\n"
                     for i in range(120_000))
    p.write_text("grid: {width: 12, height: 10}\nrobots:\n" + robots)
    assert p.stat().st_size > 6_000_000
    return ["validate", str(p)]


def dense_obstacles(count: int):
    def build(tmp, template):
        d = {"name": "dense", "grid": {"width": 1000, "height": 1000},
             "obstacles": {"random_count": count}, "victims": {"random_count": 10},
             "robots": [{"start": [0, 0], "perception_radius": 3, "eta": 0.1}],
             "controller": "selfish"}
        return ["validate", scenario_file(tmp, d)]
    return build


def compare_args(*flags: str):
    def build(tmp, template):
        return ["compare", str(template / "problems"), "--solvers", "local", "--quiet",
                *[x.replace("{tmp}", str(tmp)) for x in flags]]
    return build


def afile(tmp: Path) -> Path:
    (tmp / "afile").write_text("keep me")
    return tmp / "afile"


def study_file(change: dict):
    def build(tmp, template):
        data = dict(STUDY, **change)
        (tmp / "st.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
        return ["study", str(tmp / "st.yaml"), "--out", str(tmp / "o"), "--quiet"]
    return build


def study_flags(*flags: str):
    def build(tmp, template):
        (tmp / "st.yaml").write_text(yaml.safe_dump(STUDY, sort_keys=False))
        return ["study", str(tmp / "st.yaml"), "--out", str(tmp / "o"), "--quiet", *flags]
    return build


BILLION_LAUGHS = "\n".join(
    ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    + [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]" for k in range(1, 8)]
    + ["grid: {width: 5, height: 5}", "robots: [{start: [0, 0], perception_radius: 2, eta: 0.5}]"]
) + "\n"

CASES = [
    # hangs
    Case("fifo", fifo, 2, ("pipe.yaml", "FIFO")),
    Case("dev-zero", lambda t, s: ["validate", "/dev/zero"], 2, ("/dev/zero", "device")),
    Case("compare-time-limit-nan", compare_args("--time-limit", "nan"), 2, ("--time-limit",)),
    Case("compare-time-limit-inf", compare_args("--time-limit", "0.5,inf"), 2, ("--time-limit",)),
    Case("compare-time-limit-negative", compare_args("--time-limit", "-1"), 2, ("--time-limit",)),
    Case("compare-time-limit-zero", compare_args("--time-limit", "0"), 2, ("--time-limit",)),
    Case("compare-time-limit-text", compare_args("--time-limit", "soon"), 2, ("--time-limit",)),
    Case("6-MB-scenario", big_file, 2, ("big.yaml", "size cap", "SAROPT_MAX_INPUT_BYTES")),
    Case("300k-random-obstacles-on-1000x1000", dense_obstacles(300_000), 0, ("valid",)),
    Case("600k-random-obstacles-refused", dense_obstacles(600_000), 2, ("obstacles.random_count",)),
    # accepted though wrong
    Case("planner-c2-inf", validate(yaml_text("planner: {c2: .inf}")), 2, ("planner.c2", "finite")),
    Case("supervisor-w1-inf", validate(yaml_text("supervisor: {w1: .inf}")), 2,
         ("supervisor.w1", "finite")),
    Case("health-alpha-inf", validate(mutated(victims__health_model__alpha=float("inf"))), 2,
         ("victims.health_model.alpha", "finite")),
    Case("time-limit-inf", validate(yaml_text("supervisor: {time_limit_s: .inf}")), 2,
         ("supervisor.time_limit_s", "finite")),
    Case("steps-base-60", validate(yaml_text("steps: 1:10")), 2, ("steps", "'1:10'")),
    Case("steps-1e400", validate(yaml_text("steps: 1e400")), 2, ("steps",)),
    Case("duplicate-key", validate(yaml_text("seed: 1", "seed: 2")), 2, ("duplicate key", "seed")),
    Case("duplicate-nested-key", validate(yaml_text("grid: {width: 12, width: 10, height: 10}")), 2,
         ("duplicate key", "width")),
    Case("seed-true", validate(yaml_text("seed: true")), 2, ("seed", "boolean")),
    Case("eta-true", validate(mutated(robots__0__eta=True)), 2, ("robots.0.eta", "boolean")),
    Case("eta-nan", validate(mutated(robots__0__eta=float("nan"))), 2, ("robots.0.eta", "finite")),
    Case("normalise-yes", validate(yaml_text("supervisor: {normalise: yes}")), 2,
         ("supervisor.normalise",)),
    Case("fuzzy-resolution-bool", validate(yaml_text("fuzzy: {rho_resolution: true}")), 2,
         ("fuzzy.rho_resolution",)),
    Case("fuzzy-corner-nan", validate(yaml_text(
        "fuzzy: {c: {unknown: [0, 0, 0.2, .nan], partial: [0.2, 0.45, 0.55, 0.8], "
        "known: [0.55, 0.8, 1, 1]}}")), 2, ("fuzzy.c",)),
    Case("solver-options-bogus", validate(mutated(controller="cooperative", solver="milp",
                                                  supervisor__solver_options={"bogus": 3})), 2,
         ("supervisor.solver_options", "bogus")),
    Case("solver-options-bogus-local", validate(mutated(controller="pure_mpc",
                                                        supervisor__solver_options={"bogus": 3})), 2,
         ("supervisor.solver_options", "bogus")),
    Case("solver-option-nan", validate(yaml_text("supervisor: {solver_options: {depth: .nan}}")), 2,
         ("supervisor.solver_options.depth", "finite")),
    Case("name-nul", validate(mutated(name="a\0b")), 2, ("name",)),
    # escapes
    Case("name-parent-dirs", solve(data=mutated(name="../../escaped")), 2, ("name", "label")),
    Case("name-absolute", solve(data=mutated(name="/tmp/escaped")), 2, ("name", "label")),
    Case("name-dot", validate(mutated(name=".hidden")), 2, ("name",)),
    Case("name-newline", validate(mutated(name="ok\n")), 2, ("name",)),
    # exit 1 for the user's mistakes
    Case("out-under-a-file", lambda t, s: solve("--out", str(afile(t) / "sub"))(t, s), 2,
         ("--out", "afile", "not a directory")),
    Case("out-is-a-file", lambda t, s: solve("--out", str(afile(t)))(t, s), 2, ("--out", "afile")),
    Case("dump-under-a-file", lambda t, s: solve("--out", "{tmp}/o", "--dump-problems",
                                                 str(afile(t) / "p"))(t, s), 2,
         ("--dump-problems", "afile")),
    Case("dump-is-out", solve("--out", "{tmp}/o", "--dump-problems", "{tmp}/o"), 2,
         ("--dump-problems",)),
    Case("compare-out-is-a-directory", compare_args("--out", "{tmp}"), 2, ("--out", "directory")),
    Case("compare-out-under-a-file", lambda t, s: compare_args("--out", str(afile(t) / "c.csv"))(t, s),
         2, ("--out", "afile")),
    Case("compare-unknown-solver", compare_args("--solvers", "gurobi"), 2, ("--solvers", "gurobi")),
    Case("corrupt-metrics-resume", lambda t, s: damage_json(t, s, "metrics.json", "{half"), 0,
         (RUN, "damaged", "set aside")),
    Case("corrupt-run-json-resume", lambda t, s: damage_json(t, s, "run.json", "{half"), 0,
         (RUN, "damaged")),
    Case("corrupt-run-json-remanifested", lambda t, s: damage_json(t, s, "run.json", "[]", True), 0,
         (RUN, "run.json")),
    Case("corrupt-metrics-report", lambda t, s: damage_json(t, s, "metrics.json", "{half",
                                                            cmd="report"), 0, (RUN, "damaged")),
    Case("truncated-problem-file", lambda t, s: truncated_problem(t, s), 2,
         ("problem_", "truncated or corrupt")),
    Case("eta-nan-names-the-reason", validate(mutated(robots__0__eta=float("nan"))), 2,
         ("robots.0.eta: Input should be a finite number",)),
    Case("too-many-random-victims", validate(mutated(victims__random_count=500)), 2,
         ("victims.random_count", "random victims do not fit")),
    Case("obstacles-and-victims-do-not-fit", validate(mutated(obstacles__random_count=100,
                                                              victims__random_count=20)), 2,
         ("obstacles.random_count",)),
    # silently accepted damage
    Case("certainty-999-resume", lambda t, s: metrics_with(t, s, final_certainty_percent=999), 0,
         (RUN, "final_certainty_percent")),
    Case("certainty-999-report", lambda t, s: metrics_with(t, s, cmd="report",
                                                           final_certainty_percent=999), 0,
         (RUN, "final_certainty_percent")),
    Case("truncated-trajectories-resume", lambda t, s: truncated_trajectories(t, s), 0,
         (RUN, "trajectories.csv")),
    Case("truncated-trajectories-report", lambda t, s: truncated_trajectories(t, s, "report"), 0,
         (RUN, "trajectories.csv")),
    Case("checksum-mismatch-resume", lambda t, s: damage_json(
        t, s, "metrics.json", (s / "out" / RUN / "metrics.json").read_text().replace('"tiny"', '"tinz"')),
        0, (RUN, "checksum")),
    # CLI numbers
    Case("steps-negative", solve("--steps", "-1"), 2, ("--steps",)),
    Case("steps-float", solve("--steps", "1e3"), 2, ("--steps",)),
    Case("steps-too-many", solve("--steps", "100001"), 2, ("--steps",)),
    Case("seed-negative", solve("--seed", "-1"), 2, ("--seed",)),
    Case("seed-text", solve("--seed", "true"), 2, ("--seed",)),
    Case("seed-huge", solve("--seed", "9" * 30), 2, ("--seed",)),
    Case("jobs-zero", study_flags("--jobs", "0"), 2, ("--jobs",)),
    Case("jobs-huge", study_flags("--jobs", "100000000"), 2, ("--jobs",)),
    Case("study-seeds-zero", study_flags("--seeds", "0"), 2, ("--seeds",)),
    Case("study-steps-nan", study_flags("--steps", "nan"), 2, ("--steps",)),
    Case("study-time-limit-nan", study_file({"time_limit_s": float("nan")}), 2,
         ("time_limit_s", "finite")),
    Case("study-seeds-bool", study_file({"seeds": [True]}), 2, ("seeds",)),
    Case("study-name-escape", study_file({"name": "../up"}), 2, ("name",)),
    # files
    Case("missing-file", lambda t, s: ["validate", str(t / "nowhere.yaml")], 2, ("nowhere.yaml",)),
    Case("directory", lambda t, s: ["validate", str(t)], 2, ("directory",)),
    Case("empty-file", validate(""), 2, ("empty",)),
    Case("binary-file", lambda t, s: ["validate", _write_bytes(t / "b.yaml", b"\xff\xfe\x00")], 2,
         ("b.yaml",)),
    Case("nul-in-text", lambda t, s: ["validate", _write_bytes(t / "n.yaml", b"grid: \x00")], 2,
         ("n.yaml",)),
    Case("yaml-1.1-directive", validate(yaml_text("%YAML 1.1", "steps: 1:10")), 2, ("%YAML 1.1",)),
    Case("billion-laughs", validate(BILLION_LAUGHS), 2, ("expands",)),
    Case("python-tag", validate(yaml_text("name: !!python/object/apply:os.system [ls]")), 2,
         ("broken YAML", "line")),
    Case("top-level-list", validate("- 1\n- 2\n"), 2, ("mapping",)),
    Case("study-file-to-validate", lambda t, s: ["validate", str(_study_yaml(t))], 2,
         ("saropt study",)),
    Case("study-file-to-solve", lambda t, s: ["solve", str(_study_yaml(t)), "--quiet"], 2,
         ("saropt study",)),
    Case("typo-key", validate(mutated(grid={"width": 12, "heigth": 10})), 2,
         ("grid.heigth", "did you mean `height`", "grid.height")),
    Case("report-not-a-study", lambda t, s: ["report", str(t)], 2, ("results.csv",)),
    Case("report-corrupt-study-json", lambda t, s: _corrupt_study_json(t, s), 2, ("study.json",)),
    Case("unknown-flag", lambda t, s: ["solve", "--frobnicate"], 2, ("--frobnicate",)),
    Case("unknown-command", lambda t, s: ["frobnicate"], 2, ("invalid choice",)),
    Case("size-cap-variable-bad", lambda t, s: ["validate", scenario_file(t, small_scenario())], 2,
         ("SAROPT_MAX_INPUT_BYTES",)),
]


def _write_bytes(p: Path, data: bytes) -> str:
    p.write_bytes(data)
    return str(p)


def _study_yaml(tmp: Path) -> Path:
    (tmp / "st.yaml").write_text(yaml.safe_dump(STUDY, sort_keys=False))
    return tmp / "st.yaml"


def _corrupt_study_json(tmp, template):
    _, out = study_copy(tmp, template)
    (out / "study.json").write_text("{broken")
    return ["report", str(out), "--quiet"]


def test_the_table_covers_the_issue():
    assert len(CASES) >= 60
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_input(case, tmp_path, stored_study, capsys, monkeypatch):
    if case.id == "size-cap-variable-bad":
        monkeypatch.setenv("SAROPT_MAX_INPUT_BYTES", "lots")
    monkeypatch.chdir(tmp_path)
    work = tmp_path / "w"
    work.mkdir()
    argv = case.argv(work, stored_study)
    capsys.readouterr()
    with hang_guard():
        code = main(argv)
    out, err = capsys.readouterr()
    assert code == case.code, (argv, out, err)
    assert "Traceback" not in err
    text = err if case.code else out + err
    for needle in case.needles:
        assert needle in text, (needle, err)
    if case.code == 2:
        first = [line for line in err.splitlines() if line.strip()][0]
        assert first.startswith("saropt: error: "), err
    assert not (tmp_path / "saropt-out").exists() or case.code == 0
    if "afile" in " ".join(case.needles):
        assert (work / "afile").read_text() == "keep me"


def test_escaping_names_write_nothing_outside(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("../../escaped", "/tmp/saropt-escaped", "..", "a/b"):
        f = scenario_file(tmp_path, small_scenario(name=name))
        assert main(["solve", f, "--quiet", "--no-plots"]) == 2
    assert not (tmp_path / "saropt-out").exists()
    assert not Path("/tmp/saropt-escaped").exists()
    assert not (tmp_path.parent / "escaped").exists()


def test_broken_pipe_exits_2_with_one_line(tmp_path):
    """`saropt schema | head -1`: the reader has gone away; exit 2, one line, no traceback.

    The pipe's read end is closed before the process starts, so its first write fails
    whatever the pipe buffer's size (no race with the reader).
    """
    code = "import sys; from saropt.cli import main; sys.exit(main(sys.argv[1:]))"
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.Popen([sys.executable, "-c", code, "schema"], stdout=w,
                                stderr=subprocess.PIPE)
    finally:
        os.close(w)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=600) == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "broken pipe" in lines[0] and "Traceback" not in err


def test_disk_full_is_exit_2_and_leaves_no_folder(tmp_path, capsys, monkeypatch):
    """ENOSPC while the outputs are written: exit 2 naming the file, nothing half-written."""
    import errno

    from saropt import output

    real = output.atomic_write_bytes
    calls = {"n": 0}

    def full(path, data):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, data)

    monkeypatch.setattr(output, "atomic_write_bytes", full)
    f = scenario_file(tmp_path, small_scenario(steps=5))
    code = main(["solve", f, "--out", str(tmp_path / "o"), "--quiet", "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2 and "no space left" in err and "trajectories.csv" in err, err
    assert not (tmp_path / "o").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["s.yaml"]


def test_a_bug_is_exit_1_with_a_log_file(tmp_path, capsys, monkeypatch):
    from saropt import cli

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)

    def boom(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(cli, "cmd_schema", boom)
    assert main(["schema"]) == 1
    err = capsys.readouterr().err
    logs = list(tmp_path.glob("saropt-crash-*.log"))
    assert len(logs) == 1 and str(logs[0]) in err and "Traceback" not in err
    assert "ZeroDivisionError" in logs[0].read_text() and "Traceback" in logs[0].read_text()


def test_files_follow_the_umask(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        f = scenario_file(tmp_path, small_scenario(steps=3))
        assert main(["solve", f, "--out", str(tmp_path / "o"), "--quiet", "--no-plots"]) == 0
    finally:
        os.umask(old)
    modes = {p.name: p.stat().st_mode & 0o777 for p in (tmp_path / "o").iterdir()}
    assert set(modes.values()) == {0o644}, modes
    assert (tmp_path / "o").stat().st_mode & 0o777 == 0o755


def test_validate_lists_every_problem_one_line_each(tmp_path, capsys):
    d = small_scenario(seed=True)
    d["grid"] = {"width": 12, "heigth": 10}
    d["robots"][0]["eta"] = float("nan")
    code = main(["validate", scenario_file(tmp_path, d)])
    err = capsys.readouterr().err
    assert code == 2
    lines = [line for line in err.splitlines() if line.startswith("saropt: error: ")]
    keys = [line.split(": ")[3] for line in lines]
    assert keys == ["seed", "grid.height", "grid.heigth", "robots.0.eta"], lines
    assert "did you mean `height`?" in lines[2]


def test_random_obstacles_match_the_plain_algorithm():
    """The linear-cost placement keeps exactly what trying each cell with a full labelling keeps."""
    from scipy import ndimage

    from saropt.world.layout import _place_obstacles

    eight = np.ones((3, 3), dtype=int)

    def count(free):
        return ndimage.label(free, structure=eight)[1]

    def plain(obst, n, reserved, rng):
        obst = obst.copy()
        base = count(~obst)
        placed = 0
        for flat in rng.permutation(np.flatnonzero(~obst.ravel() & ~reserved.ravel())):
            x, y = np.unravel_index(flat, obst.shape)
            obst[x, y] = True
            if count(~obst) > base:
                obst[x, y] = False
                continue
            placed += 1
            if placed == n:
                return obst
        return None

    for seed in range(120):
        g = np.random.default_rng(seed)
        lx, ly = (int(v) for v in g.integers(3, 22, size=2))
        obst = g.random((lx, ly)) < g.random() * 0.3
        reserved = g.random((lx, ly)) < 0.05
        n = int(g.integers(1, max(2, int((~obst & ~reserved).sum()))))
        want = plain(obst, n, reserved, np.random.default_rng(seed))
        try:
            got = _place_obstacles(obst, n, reserved, np.random.default_rng(seed))
        except ValueError:
            got = None
        assert (want is None) == (got is None), seed
        if want is not None:
            assert np.array_equal(want, got), seed
