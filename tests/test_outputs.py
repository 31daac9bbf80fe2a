"""All-or-nothing output folders of `saropt solve`: refusal, --force, manifests, kills mid-write."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import small_scenario

from saropt.cli import main
from saropt.output import MANIFEST_FILE, manifest_problems, run_folder_problems

HARNESS = """
import os, signal, sys
from saropt import output
from saropt.cli import main

point, sig = os.environ["KILL_AT"], getattr(signal, os.environ["KILL_SIGNAL"])
# a shell starting jobs in the background without job control ignores SIGINT in them
signal.signal(signal.SIGINT, signal.default_int_handler)
count = {"n": 0}
real_write, real_exchange = output.atomic_write_bytes, output._exchange

def write(path, data):
    count["n"] += 1
    if point == f"write{count['n']}":
        os.kill(os.getpid(), sig)
    return real_write(path, data)

def exchange(a, b):
    done = real_exchange(a, b)
    if point == "exchanged":
        os.kill(os.getpid(), sig)
    return done

output.atomic_write_bytes, output._exchange = write, exchange
sys.exit(main(sys.argv[1:]))
"""

DETERMINISTIC = ("trajectories.csv", "victims.csv", "final_state.npz")


def scenario(tmp: Path, **over) -> str:
    p = tmp / "s.yaml"
    p.write_text(yaml.safe_dump(small_scenario(**over), sort_keys=False))
    return str(p)


def content(folder: Path) -> dict[str, bytes]:
    return {n: (folder / n).read_bytes() for n in DETERMINISTIC}


def test_a_folder_with_files_needs_force_which_replaces_it_whole(tmp_path, capsys):
    f = scenario(tmp_path, steps=5)
    out = tmp_path / "o"
    assert main(["solve", f, "--out", str(out), "--quiet"]) == 0
    assert (out / "paths.png").is_file() and not manifest_problems(out)
    before = (out / "metrics.json").read_bytes()
    assert main(["solve", f, "--out", str(out), "--quiet", "--no-plots", "--seed", "9"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "--force" in err
    assert (out / "metrics.json").read_bytes() == before
    assert main(["solve", f, "--out", str(out), "--quiet", "--no-plots", "--seed", "9",
                 "--force"]) == 0
    assert not (out / "paths.png").exists()  # no stale PNG of the old run
    assert json.loads((out / "metrics.json").read_text())["seed"] == 9
    assert not run_folder_problems(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "s.yaml"]


def test_dump_problems_all_or_nothing_and_counted(tmp_path, capsys):
    data = small_scenario(controller="cooperative", solver="local", steps=12)
    data["supervisor"]["tau_int"] = 0
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    dump = tmp_path / "probs"
    assert main(["solve", str(f), "--out", str(tmp_path / "o"), "--no-plots",
                 "--dump-problems", str(dump)]) == 0
    out = capsys.readouterr().out
    n = len(list(dump.glob("problem_*.npz")))
    calls = json.loads((tmp_path / "o" / "metrics.json").read_text())["supervisor_calls"]
    assert n == calls > 0
    assert f"wrote {n} supervisor problems to {dump}/" in out
    assert not manifest_problems(dump)
    # a reused dump folder is refused, then replaced whole: never problems of two runs
    (dump / "problem_99999_999.npz").write_bytes(b"old")
    assert main(["solve", str(f), "--out", str(tmp_path / "o2"), "--quiet", "--no-plots",
                 "--dump-problems", str(dump)]) == 2
    assert "--dump-problems" in capsys.readouterr().err
    assert main(["solve", str(f), "--out", str(tmp_path / "o2"), "--quiet", "--no-plots",
                 "--dump-problems", str(dump), "--force"]) == 0
    assert not (dump / "problem_99999_999.npz").exists()
    # inside --out, the dump is part of the run folder and its manifest
    assert main(["solve", str(f), "--out", str(tmp_path / "o3"), "--quiet", "--no-plots",
                 "--dump-problems", str(tmp_path / "o3" / "problems")]) == 0
    files = json.loads((tmp_path / "o3" / MANIFEST_FILE).read_text())["files"]
    assert sum(name.startswith("problems/") for name in files) == calls


def test_zero_problems_is_said(tmp_path, capsys):
    f = scenario(tmp_path, steps=3)
    assert main(["solve", f, "--out", str(tmp_path / "o"), "--no-plots",
                 "--dump-problems", str(tmp_path / "p")]) == 0
    assert "wrote 0 supervisor problems" in capsys.readouterr().out


def test_a_damaged_folder_fails_its_manifest(tmp_path):
    f = scenario(tmp_path, steps=4)
    out = tmp_path / "o"
    assert main(["solve", f, "--out", str(out), "--quiet", "--no-plots"]) == 0
    p = out / "victims.csv"
    p.write_bytes(p.read_bytes()[:-10])
    assert any("victims.csv" in s for s in manifest_problems(out))
    (out / MANIFEST_FILE).unlink()
    assert manifest_problems(out) == [f"no {MANIFEST_FILE} (the folder was never completed)"]


KILL_POINTS = [f"write{k}" for k in range(1, 7)] + ["exchanged"]


@pytest.mark.slow
@pytest.mark.parametrize("sig", ["SIGKILL", "SIGTERM", "SIGINT"])
def test_killing_solve_while_it_writes_leaves_the_old_or_the_new_folder(tmp_path, sig):
    """A signal at every write (and just after the swap) of a --force run over an old folder."""
    harness = tmp_path / "harness.py"
    harness.write_text(HARNESS)
    f = scenario(tmp_path, steps=6)
    out, ref = tmp_path / "o", tmp_path / "ref"
    base = [sys.executable, str(harness), "solve", f, "--quiet", "--no-plots"]
    env = dict(os.environ, KILL_AT="never", KILL_SIGNAL=sig)
    assert subprocess.run([*base, "--out", str(out), "--seed", "1"], env=env, timeout=120).returncode == 0
    assert subprocess.run([*base, "--out", str(ref), "--seed", "2"], env=env, timeout=120).returncode == 0
    old, new = content(out), content(ref)
    assert old != new
    seen = set()
    for point in KILL_POINTS:
        env["KILL_AT"] = point
        proc = subprocess.run([*base, "--out", str(out), "--seed", "2", "--force"], env=env,
                              timeout=120, capture_output=True, text=True)
        assert proc.returncode != 0, (point, proc.stderr)  # it was stopped
        assert "Traceback" not in proc.stderr
        assert not run_folder_problems(out), (point, run_folder_problems(out))
        now = content(out)
        assert now in (old, new), point
        seen.add("new" if now == new else "old")
        if now == new:  # back to the old run for the next kill point
            env["KILL_AT"] = "never"
            assert subprocess.run([*base, "--out", str(out), "--seed", "1", "--force"], env=env,
                                  timeout=120).returncode == 0
    assert seen == {"old", "new"}  # the kills fell before and after the swap
    env["KILL_AT"] = "never"
    assert subprocess.run([*base, "--out", str(out), "--seed", "2", "--force"], env=env,
                          timeout=120).returncode == 0
    assert content(out) == new
    assert sorted(p.name for p in tmp_path.iterdir()) == ["harness.py", "o", "ref", "s.yaml"]


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    """SIGTERM during a run: exit 143, the temporary folder removed, no old folder touched."""
    harness = tmp_path / "harness.py"
    harness.write_text(HARNESS)
    f = scenario(tmp_path, steps=6)
    env = dict(os.environ, KILL_AT="write3", KILL_SIGNAL="SIGTERM")
    proc = subprocess.run([sys.executable, str(harness), "solve", f, "--quiet", "--no-plots",
                           "--out", str(tmp_path / "o")], env=env, timeout=120,
                          capture_output=True, text=True)
    assert proc.returncode == 143 and "terminated" in proc.stderr, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["harness.py", "s.yaml"]


def test_force_never_replaces_a_folder_saropt_did_not_write(tmp_path, capsys, monkeypatch):
    f = scenario(tmp_path, steps=3)
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "chapter1.tex").write_text("precious")
    assert main(["solve", f, "--out", str(mine), "--quiet", "--no-plots", "--force"]) == 2
    assert "did not write" in capsys.readouterr().err
    assert (mine / "chapter1.tex").read_text() == "precious"
    out = tmp_path / "o"
    assert main(["solve", f, "--out", str(out), "--quiet", "--no-plots"]) == 0
    monkeypatch.chdir(out)
    assert main(["solve", f, "--out", ".", "--quiet", "--no-plots", "--force"]) == 2
    assert "current directory" in capsys.readouterr().err
    assert (out / "metrics.json").is_file()


def test_force_keeps_a_folder_holding_the_users_own_files(tmp_path, capsys):
    out = tmp_path / "o"
    f = scenario(tmp_path, steps=3)
    assert main(["solve", f, "--out", str(out), "--quiet", "--no-plots"]) == 0
    kept = out / "s.yaml"
    kept.write_text(Path(f).read_text())
    assert main(["solve", str(kept), "--out", str(out), "--quiet", "--no-plots", "--force"]) == 2
    assert "did not write" in capsys.readouterr().err and kept.is_file()
