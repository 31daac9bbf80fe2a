"""Nothing finished is replaced without --force, no output overwrites an input, and a killed
or failed write leaves nothing half-done: the output side of the hostile set."""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import small_scenario

from saropt.cli import main
from saropt.output import StagedFolder, TargetAppeared, atomic_write_bytes, manifest_problems

HANG_S = 600


def write(tmp: Path, data, name: str = "s.yaml") -> str:
    p = tmp / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(p)


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """A solved run with plots and dumped problems, and a finished two-run study."""
    root = tmp_path_factory.mktemp("hostile-out")
    data = small_scenario(controller="cooperative", solver="local", steps=8)
    data["supervisor"]["tau_int"] = 0
    f = write(root, data)
    assert main(["solve", f, "--out", str(root / "run"), "--quiet", "--no-plots",
                 "--dump-problems", str(root / "probs")]) == 0
    study = {"name": "tiny", "base": small_scenario(steps=4), "seeds": [1, 2], "steps": 4,
             "controllers": ["selfish"], "plots": False}
    sf = write(root, study, "study.yaml")
    assert main(["study", sf, "--out", str(root / "study"), "--quiet"]) == 0
    return root


# --- solve -----------------------------------------------------------------------------------


def test_two_concurrent_solves_into_one_folder_keep_one_result(tmp_path):
    f = write(tmp_path, small_scenario(steps=15))
    out = tmp_path / "same"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    procs = [subprocess.Popen([sys.executable, "-m", "saropt.cli", "solve", f, "--out", str(out),
                               "--quiet", "--no-plots", "--seed", str(seed)], env=env,
                              stderr=subprocess.PIPE, text=True, cwd=tmp_path) for seed in (1, 2)]
    results = [(p.wait(timeout=HANG_S), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    loser = next(err for code, err in results if code == 2)
    # which message depends on whether the two overlapped (the commit refused) or not (the
    # check before the work refused); the commit race itself is tested deterministically below
    assert ("another result appeared" in loser or "already holds files" in loser), loser
    assert len(loser.strip().splitlines()) == 1
    winner_seed = next(seed for (code, _), seed in zip(results, (1, 2)) if code == 0)
    assert manifest_problems(out) == []
    assert json.loads((out / "scenario.json").read_text())["seed"] == winner_seed
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".same.tmp-")]


def test_a_commit_onto_a_folder_that_appeared_keeps_it(tmp_path):
    target = tmp_path / "o"
    stage = StagedFolder(target)
    (stage.path / "mine.txt").write_text("mine")
    target.mkdir()
    (target / "theirs.txt").write_text("theirs")
    with pytest.raises(TargetAppeared):
        stage.commit()
    stage.discard()
    assert sorted(p.name for p in target.iterdir()) == ["theirs.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["o"]


def test_a_file_commit_without_replace_keeps_the_other_file(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("theirs")
    with pytest.raises(TargetAppeared):
        atomic_write_bytes(p, b"mine", replace=False)
    assert p.read_text() == "theirs" and [q.name for q in tmp_path.iterdir()] == ["t.csv"]


@pytest.mark.parametrize("where", ["scenario-folder", "scenario-file"])
def test_solve_never_writes_over_its_input(tmp_path, capsys, where):
    f = write(tmp_path, small_scenario(steps=2))
    out = tmp_path if where == "scenario-folder" else Path(f)
    for force in ([], ["--force"]):
        assert main(["solve", f, "--out", str(out), "--quiet", "--no-plots", *force]) == 2
        assert "--out" in capsys.readouterr().err
    assert yaml.safe_load(Path(f).read_text())["steps"] == 2


# --- compare ---------------------------------------------------------------------------------


@pytest.mark.parametrize("target", ["problem", "manifest", "npz-name"])
def test_compare_never_writes_over_its_input(stored, tmp_path, capsys, target):
    probs = tmp_path / "probs"
    shutil.copytree(stored / "probs", probs)
    first = sorted(probs.glob("problem_*.npz"))[0]
    out = {"problem": first, "manifest": probs / "manifest.json",
           "npz-name": probs / "problem_99999_000.npz"}[target]
    before = {p.name: p.read_bytes() for p in probs.iterdir()}
    assert main(["compare", str(probs), "--solvers", "local", "--out", str(out), "--quiet",
                 "--force"]) == 2
    assert "--out" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in probs.iterdir()} == before


def test_compare_replaces_its_table_only_with_force(stored, tmp_path, capsys):
    out = tmp_path / "c.csv"
    args = ["compare", str(stored / "probs"), "--solvers", "local", "--out", str(out), "--quiet"]
    assert main(args) == 0
    first = out.read_bytes()
    out.write_text("keep me")
    assert main(args) == 2 and "--force" in capsys.readouterr().err
    assert out.read_text() == "keep me"
    assert main([*args, "--force"]) == 0
    assert out.read_text().splitlines()[0] == first.decode().splitlines()[0]  # a table again


# --- render ----------------------------------------------------------------------------------


def test_render_output_is_accepted_by_solve_force(stored, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(stored / "run", run)
    assert main(["render", str(run), "--quiet"]) == 0
    assert (run / "animation.gif").is_file()
    f = write(tmp_path, small_scenario(steps=3))
    assert main(["solve", f, "--out", str(run), "--quiet", "--no-plots", "--force"]) == 0, \
        capsys.readouterr().err
    assert not (run / "animation.gif").exists() and manifest_problems(run) == []


def test_render_replaces_only_with_force_and_never_a_special_file(stored, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(stored / "run", run)
    gif = tmp_path / "a.gif"
    gif.write_text("keep me")
    assert main(["render", str(run), "--out", str(gif), "--quiet"]) == 2
    assert "--force" in capsys.readouterr().err and gif.read_text() == "keep me"
    assert main(["render", str(run), "--out", str(gif), "--quiet", "--force"]) == 0
    assert gif.read_bytes()[:3] == b"GIF"
    fifo = tmp_path / "p.gif"
    os.mkfifo(fifo)
    assert main(["render", str(run), "--out", str(fifo), "--quiet", "--force"]) == 2
    assert "not a regular file" in capsys.readouterr().err
    assert fifo.is_fifo()


def test_render_follows_the_umask_and_leaves_no_temp_file(stored, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(stored / "run", run)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, timeout=HANG_S).stdout.strip()
    stale = run / f".animation.gif.tmp-{dead}-deadbeef.gif"
    stale.write_bytes(b"")  # what a killed render leaves
    old = os.umask(0o027)
    try:
        assert main(["render", str(run), "--quiet"]) == 0
    finally:
        os.umask(old)
    assert (run / "animation.gif").stat().st_mode & 0o777 == 0o640
    assert not [p.name for p in run.iterdir() if p.name.startswith(".")]


def test_an_interrupted_render_removes_its_temp_file(stored, tmp_path, monkeypatch):
    from saropt import render

    run = tmp_path / "run"
    shutil.copytree(stored / "run", run)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(render, "gif_palette", interrupted)
    assert main(["render", str(run), "--quiet"]) == 130
    assert not [p.name for p in run.iterdir() if p.name.startswith(".") or p.suffix == ".gif"]


# --- report ----------------------------------------------------------------------------------


def test_a_failed_report_leaves_the_old_one_whole(stored, tmp_path, capsys, monkeypatch):
    from saropt.studies import report

    study = tmp_path / "study"
    shutil.copytree(stored / "study", study)
    assert main(["report", str(study), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in (study / "report").iterdir()}
    real, calls = report.atomic_write_bytes, {"n": 0}

    def full(path, data, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, data, *a, **kw)

    monkeypatch.setattr(report, "atomic_write_bytes", full)
    monkeypatch.setattr(report.agg, "write_table", lambda *a, **k: full(Path(a[0]), b""))
    assert main(["report", str(study), "--quiet"]) == 2
    assert "no space" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in (study / "report").iterdir()} == before
    assert not [p.name for p in study.iterdir() if p.name.startswith(".report")]


def test_report_reads_no_run_outside_the_study(stored, tmp_path, capsys):
    study = tmp_path / "study"
    shutil.copytree(stored / "study", study)
    outside = tmp_path / "elsewhere" / "seed777"
    shutil.copytree(study / "small" / "selfish" / "seed001", outside)
    (study / "small" / "selfish" / "seed777").symlink_to(outside, target_is_directory=True)
    assert main(["report", str(study), "--quiet"]) == 0, capsys.readouterr().err
    text = (study / "report" / "report.md").read_text()
    assert "2 finished runs" in text and "seed777" not in text

    from saropt.errors import InputError
    from saropt.studies.aggregate import load_runs

    row = {"run_dir": "../elsewhere/seed777"}
    with pytest.raises(InputError, match="outside the study"):
        load_runs(study, [row])
