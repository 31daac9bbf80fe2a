"""Dumped supervisor problems are inputs like scenarios: each damaged field is refused with
exit 2 and one line naming the file and the field, before anything is solved."""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import small_scenario

import saropt
from saropt.cli import main
from saropt.errors import InputError
from saropt.problem_files import load_problem_file


@pytest.fixture(scope="module")
def original(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("hostile-problems")
    data = small_scenario(controller="cooperative", solver="local", steps=6)
    data["supervisor"]["tau_int"] = 0
    f = root / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["solve", str(f), "--out", str(root / "run"), "--quiet", "--no-plots",
                 "--dump-problems", str(root / "p")]) == 0
    return sorted((root / "p").glob("problem_*.npz"))[0]


def arrays_of(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as d:
        return {k: d[k] for k in d.files}


def with_meta(arrays: dict, **change) -> dict:
    meta = json.loads(str(arrays["meta"]))
    meta.update(change)
    return dict(arrays, meta=np.array(json.dumps(meta)))


def damaged(original: Path, tmp: Path, change) -> Path:
    a = arrays_of(original)
    a = change(a)
    d = tmp / "p"
    d.mkdir(exist_ok=True)
    path = d / "problem_00001_000.npz"
    np.savez_compressed(path, **a)
    return path


CASES = {
    "nan-z": (lambda a: dict(a, z=np.full_like(a["z"], np.nan)), "z"),
    "z-above-one": (lambda a: dict(a, z=a["z"] + 2), "z"),
    "nan-priority": (lambda a: dict(a, priority=np.full_like(a["priority"], np.nan)), "priority"),
    "negative-eta": (lambda a: dict(a, eta=-a["eta"]), "eta"),
    "radius-1e9": (lambda a: dict(a, radius=a["radius"] * 0 + 1e9), "radius"),
    "start-outside": (lambda a: dict(a, starts=a["starts"] + 500), "starts"),
    "float-starts": (lambda a: dict(a, starts=a["starts"] + 0.5), "starts"),
    "victim-outside": (lambda a: dict(a, victim_pos=np.array([[-1, 0]]), victim_age=np.array([0]),
                                      victim_health=np.array([50.0])), "victim_pos"),
    "health-200": (lambda a: dict(a, victim_pos=np.array([[0, 0]]), victim_age=np.array([0]),
                                  victim_health=np.array([200.0])), "victim_health"),
    "priority-wrong-shape": (lambda a: dict(a, priority=a["priority"][:, :-1]), "priority"),
    "grid-too-small": (lambda a: dict(a, z=np.zeros((1, 1)), obstacles=np.zeros((1, 1), bool)), "z"),
    "missing-array": (lambda a: {k: v for k, v in a.items() if k != "eta"}, "eta"),
    "horizon-50": (lambda a: with_meta(a, horizon=50), "meta.horizon"),
    "horizon-float": (lambda a: with_meta(a, horizon=3.5), "meta.horizon"),
    "normalise-no": (lambda a: with_meta(a, normalise="no"), "meta.normalise"),
    "chance-2": (lambda a: with_meta(a, chance_epsilon=2), "meta.chance_epsilon"),
    "lam-nan": (lambda a: with_meta(a, lam=float("nan")), "meta.lam"),
    "w1-negative": (lambda a: with_meta(a, w1=-1), "meta.w1"),
    "unknown-meta": (lambda a: with_meta(a, surprise=1), "meta.surprise"),
    "meta-not-json": (lambda a: dict(a, meta=np.array("{nope")), "meta"),
    "warm-outside": (lambda a: dict(a, **{f"warm_{i}": np.array([[900, 900]])
                                         for i in range(len(a["starts"]))}), "warm_0"),
    "warm-missing-robot": (lambda a: dict(a, warm_0=a["starts"][:1]), "warm"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_damaged_field_is_named(original, tmp_path, capsys, case):
    change, field = CASES[case]
    path = damaged(original, tmp_path, change)
    if case == "warm-missing-robot":
        a = arrays_of(path)
        a = {k: v for k, v in a.items() if not k.startswith("warm_") or k == "warm_0"}
        if len(a["starts"]) < 2:
            pytest.skip("needs two robots")
        np.savez_compressed(path, **a)
    with pytest.raises(InputError) as info:
        load_problem_file(path)
    assert field in str(info.value) and str(path) in str(info.value)
    assert main(["compare", str(path.parent), "--solvers", "local", "--quiet",
                 "--out", str(tmp_path / "c.csv")]) == 2
    err = capsys.readouterr().err
    assert field in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "c.csv").exists()
    with pytest.raises(InputError, match=field.split(".")[-1]):
        saropt.solve(path, solver="local")


def test_the_original_loads_and_solves(original):
    problem, warm = load_problem_file(original)
    assert problem.n_robots == 2 and warm is not None
    assert saropt.solve(original, solver="local").status.has_solution


def test_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    d = tmp_path / "p"
    d.mkdir()
    os.mkfifo(d / "problem_00001_000.npz")
    assert main(["compare", str(d), "--solvers", "local", "--quiet",
                 "--out", str(tmp_path / "c.csv")]) == 2
    assert "FIFO" in capsys.readouterr().err


def test_declared_sizes_are_checked_before_loading(original, tmp_path, monkeypatch):
    """A small file whose header declares a huge array is refused from the header alone."""
    a = arrays_of(original)
    path = tmp_path / "problem_00001_000.npz"
    np.savez_compressed(path, **a)
    monkeypatch.setenv("SAROPT_MAX_PROBLEM_BYTES", str(path.stat().st_size + 10))
    loaded = []
    real = np.load
    monkeypatch.setattr(np, "load", lambda *x, **k: loaded.append(1) or real(*x, **k))
    with pytest.raises(InputError, match="declare more than"):
        load_problem_file(path)
    assert not loaded


def test_a_hand_made_header_with_a_huge_shape_is_refused(tmp_path):
    """A member that claims 1e12 elements: refused from its 128-byte header."""
    buf = io.BytesIO()
    header = {"descr": "<f8", "fortran_order": False, "shape": (1_000_000, 1_000_000)}
    np.lib.format.write_array_header_1_0(buf, header)
    path = tmp_path / "problem_00001_000.npz"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("z.npy", buf.getvalue())
    with pytest.raises(InputError, match="declare more than"):
        load_problem_file(path)


def test_object_arrays_are_refused(original, tmp_path):
    a = arrays_of(original)
    path = tmp_path / "problem_00001_000.npz"
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "|O", "fortran_order": False, "shape": (2,)})
    np.savez(path, **a)
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("extra.npy", buf.getvalue() + b"\x80\x04N.")
    with pytest.raises(InputError, match="objects"):
        load_problem_file(path)
