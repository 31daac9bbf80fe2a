"""Reading a dumped supervisor problem (``problem_*.npz``) as the input it is: checked before use.

A problem file is data from anywhere (``saropt compare``, ``saropt.solve(path)``), so it
is read like a scenario file:

- regular files only (a FIFO or device is refused without blocking), at most
  :func:`max_problem_bytes` on disk;
- every member's declared size (its ``.npy`` header: shape and dtype, read before the
  array) checked against the same cap before anything is loaded, no pickled objects;
- every field checked against the scenario schema's limits: shapes that agree, the
  grid 2..1000 cells a side, at most 50 robots, starts, victims and warm-start cells
  inside the grid, radius in [1.5, 50], eta in (0, 1], z in [0, 1], health in
  [0, 100], the priority map finite and in [0, rho_max], the scalars of the right
  type and range (horizon 1..30, lambda in [0, 1], ``normalise`` a boolean,
  ``chance_epsilon`` null or in (0, 1), ...);
- the supervisor call it describes bounded like one from a scenario
  (:mod:`saropt.limits`).

Every failure is an :class:`~saropt.errors.InputError` of one line naming the file
and the field.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
import zipfile
from pathlib import Path

import numpy as np

from saropt.errors import InputError

__all__ = ["DEFAULT_MAX_PROBLEM_BYTES", "PROBLEM_SIZE_VARIABLE", "load_problem_file",
           "max_problem_bytes"]

DEFAULT_MAX_PROBLEM_BYTES = 1024 ** 3
"""The largest problem file, and the largest total its arrays may declare, unless overridden."""

PROBLEM_SIZE_VARIABLE = "SAROPT_MAX_PROBLEM_BYTES"

_KINDS = {"starts": "iu", "radius": "fiu", "eta": "fiu", "priority": "fiu", "z": "fiu",
          "obstacles": "b", "victim_pos": "iu", "victim_age": "iu", "victim_health": "fiu"}
_SCALARS = {"horizon": "int", "w1": "float", "w2": "float", "lam": "float", "c1": "float",
            "c2": "float", "rho_max": "float", "normalise": "bool", "chance_epsilon": "float?",
            "stay_probability": "float", "step": "int"}


def max_problem_bytes() -> int:
    """The problem-file size cap: SAROPT_MAX_PROBLEM_BYTES if set (a positive integer), else 1 GiB."""
    text = os.environ.get(PROBLEM_SIZE_VARIABLE)
    if text is None:
        return DEFAULT_MAX_PROBLEM_BYTES
    t = text.strip()
    if not t.isdigit() or len(t) > 30 or int(t) < 1:
        raise InputError(f"{PROBLEM_SIZE_VARIABLE}={text[:40]!r}: give a positive number of bytes")
    return int(t)


def _read_regular(path: Path, cap: int) -> bytes:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a problem file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot open the file ({exc.strerror or exc.__class__.__name__})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = "a FIFO" if stat.S_ISFIFO(st.st_mode) else "not a regular file"
            raise InputError(f"{path}: is {kind}; a problem file is a regular .npz file")
        if st.st_size > cap:
            raise InputError(f"{path}: the file is {st.st_size} bytes, more than the cap of {cap} "
                             f"({PROBLEM_SIZE_VARIABLE})")
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(cap + 1)
        if len(data) > cap:
            raise InputError(f"{path}: the file is larger than the cap of {cap} ({PROBLEM_SIZE_VARIABLE})")
        return data
    finally:
        os.close(fd)


def _header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path) -> tuple[tuple, np.dtype]:
    """The shape and dtype a member's ``.npy`` header declares (the array is not read)."""
    fmt = np.lib.format
    try:
        with zf.open(info) as fh:
            version = fmt.read_magic(fh)
            if version == (1, 0):
                shape, fortran, dtype = fmt.read_array_header_1_0(fh)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = fmt.read_array_header_2_0(fh)
            else:
                raise ValueError(f"npy version {version}")
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError, SyntaxError) as exc:
        raise InputError(f"{path}: {info.filename}: not a readable array ({exc.__class__.__name__})") from None
    if dtype.hasobject:
        raise InputError(f"{path}: {info.filename}: holds Python objects; a problem file holds numbers")
    return tuple(shape), dtype


def _members(raw: bytes, path: Path, cap: int) -> dict[str, np.ndarray]:
    try:
        zf = zipfile.ZipFile(io.BytesIO(raw))
        infos = zf.infolist()
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise InputError(f"{path}: not a saved supervisor problem (truncated or corrupt: "
                         f"{exc.__class__.__name__})") from None
    if len(infos) > 200:
        raise InputError(f"{path}: {len(infos)} members; a problem file holds at most 60 robots' arrays")
    declared = 0
    for info in infos:
        if not info.filename.endswith(".npy"):
            raise InputError(f"{path}: {info.filename}: not an array member")
        shape, dtype = _header(zf, info, path)
        if any(int(s) < 0 for s in shape) or len(shape) > 3:
            raise InputError(f"{path}: {info.filename}: shape {shape} is not one of a problem")
        declared += math.prod(int(s) for s in shape) * dtype.itemsize
        if declared > cap:
            raise InputError(f"{path}: its arrays declare more than {cap} bytes "
                             f"({PROBLEM_SIZE_VARIABLE}); not loaded")
    out = {}
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as data:
            for name in data.files:
                out[name] = data[name]
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise InputError(f"{path}: not a saved supervisor problem (truncated or corrupt: "
                         f"{exc.__class__.__name__})") from None
    return out


def _bad(path: Path, field: str, reason: str) -> InputError:
    return InputError(f"{path}: {field}: {reason}")


def _meta(arrays: dict, path: Path) -> dict:
    if "meta" not in arrays:
        raise _bad(path, "meta", "missing (not a saved supervisor problem)")
    m = arrays["meta"]
    if m.dtype.kind != "U" or m.shape != () or m.dtype.itemsize > 64 * 1024:
        raise _bad(path, "meta", "must be one JSON text")
    try:
        meta = json.loads(str(m))
    except ValueError:
        raise _bad(path, "meta", "is not JSON") from None
    if not isinstance(meta, dict):
        raise _bad(path, "meta", "must be a JSON object")
    unknown = sorted(set(meta) - set(_SCALARS))
    if unknown:
        raise _bad(path, f"meta.{unknown[0][:40]}", "unknown field")
    for key, kind in _SCALARS.items():
        if key not in meta:
            raise _bad(path, f"meta.{key}", "missing")
        v = meta[key]
        if kind == "bool":
            ok = isinstance(v, bool)
        elif kind == "int":
            ok = isinstance(v, int) and not isinstance(v, bool)
        else:
            ok = (v is None and kind == "float?") or (
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v))
        if not ok:
            want = {"bool": "a boolean", "int": "a whole number", "float": "a finite number",
                    "float?": "null or a finite number"}[kind]
            raise _bad(path, f"meta.{key}", f"must be {want}, not {str(v)[:40]!r}")
    return meta


def _check_scalars(meta: dict, path: Path) -> None:
    from saropt.world.scenario import Planner, Robot, Scenario, Supervisor, Victims

    def rng(key: str, ok: bool, text: str) -> None:
        if not ok:
            raise _bad(path, f"meta.{key}", f"{meta[key]!r} is not {text}")

    h_max = _bound(Supervisor, "horizon", "le", 30)
    rng("horizon", 1 <= meta["horizon"] <= h_max, f"in 1..{h_max}")
    rng("w1", meta["w1"] >= 0, ">= 0")
    rng("w2", meta["w2"] >= 0, ">= 0")
    rng("lam", 0 <= meta["lam"] <= 1, "in [0, 1]")
    rng("c1", meta["c1"] > 0, "> 0")
    rng("c2", meta["c2"] > 0, "> 0")
    rng("rho_max", meta["rho_max"] > 0, "> 0")
    eps = meta["chance_epsilon"]
    rng("chance_epsilon", eps is None or 0 < eps < 1, "null or in (0, 1)")
    rng("stay_probability", 0 <= meta["stay_probability"] <= 1, "in [0, 1]")
    steps_max = _bound(Scenario, "steps", "le", 100000)
    rng("step", 0 <= meta["step"] <= steps_max, f"in 0..{steps_max}")
    del Planner, Robot, Victims


def _bound(model, field: str, which: str, default):
    """The ``ge``/``le`` bound pydantic ``model`` declares for ``field`` (``default`` if none)."""
    info = model.model_fields[field]
    todo = list(info.metadata)
    ann = info.annotation
    for arg in getattr(ann, "__args__", ()) or ():
        todo += list(getattr(arg, "__metadata__", ()))
    for m in todo:
        for item in getattr(m, "metadata", [m]):
            v = getattr(item, which, None)
            if v is not None:
                return v
    return default


def _arrays(arrays: dict, meta: dict, path: Path) -> dict[str, np.ndarray]:
    out = {}
    for name, kinds in _KINDS.items():
        if name not in arrays:
            raise _bad(path, name, "missing")
        a = arrays[name]
        if a.dtype.kind not in kinds:
            raise _bad(path, name, f"has dtype {a.dtype}, not {'integers' if kinds == 'iu' else 'booleans' if kinds == 'b' else 'numbers'}")
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            raise _bad(path, name, "holds NaN or infinite values")
        out[name] = a
    z = out["z"]
    if z.ndim != 2 or not (2 <= z.shape[0] <= 1000 and 2 <= z.shape[1] <= 1000):
        raise _bad(path, "z", f"shape {z.shape} is not a grid of 2..1000 cells a side")
    lx, ly = z.shape
    n = len(out["starts"]) if out["starts"].ndim == 2 else -1
    checks = [
        ("starts", out["starts"].ndim == 2 and out["starts"].shape[1:] == (2,) and 1 <= n <= 50,
         "must be (N, 2) with 1..50 robots"),
        ("radius", out["radius"].shape == (n,), "needs one entry per robot"),
        ("eta", out["eta"].shape == (n,), "needs one entry per robot"),
        ("priority", out["priority"].shape == (n, lx, ly), "must be (N, Lx, Ly)"),
        ("obstacles", out["obstacles"].shape == (lx, ly), "must be (Lx, Ly)"),
        ("victim_pos", out["victim_pos"].ndim == 2 and out["victim_pos"].shape[1:] == (2,),
         "must be (V, 2)"),
        ("victim_age", out["victim_age"].shape == (len(out["victim_pos"]),), "needs one entry per victim"),
        ("victim_health", out["victim_health"].shape == (len(out["victim_pos"]),),
         "needs one entry per victim"),
    ]
    for name, ok, text in checks:
        if not ok:
            raise _bad(path, name, f"{text} (shape {out[name].shape})")

    def inside(cells: np.ndarray) -> bool:
        return bool(((cells[:, 0] >= 0) & (cells[:, 0] < lx) & (cells[:, 1] >= 0)
                     & (cells[:, 1] < ly)).all())

    from saropt.world.scenario import Robot

    r_lo, r_hi = _bound(Robot, "perception_radius", "ge", 1.5), _bound(Robot, "perception_radius", "le", 50)
    ranges = [
        ("starts", inside(out["starts"]), f"a cell lies outside the {lx} x {ly} grid"),
        ("victim_pos", inside(out["victim_pos"]), f"a cell lies outside the {lx} x {ly} grid"),
        ("radius", bool(((out["radius"] >= r_lo) & (out["radius"] <= r_hi)).all()),
         f"must be in [{r_lo:g}, {r_hi:g}]"),
        ("eta", bool(((out["eta"] > 0) & (out["eta"] <= 1)).all()), "must be in (0, 1]"),
        ("z", bool(((z >= 0) & (z <= 1)).all()), "must be in [0, 1]"),
        ("priority", bool(((out["priority"] >= 0) & (out["priority"] <= meta["rho_max"])).all()),
         f"must be in [0, rho_max = {meta['rho_max']:g}]"),
        ("victim_age", bool((out["victim_age"] >= 0).all()), "must be >= 0"),
        ("victim_health", bool(((out["victim_health"] >= 0) & (out["victim_health"] <= 100)).all()),
         "must be in [0, 100]"),
    ]
    for name, ok, text in ranges:
        if not ok:
            raise _bad(path, name, text)
    return out


def _warm(arrays: dict, meta: dict, shape: tuple[int, int], n: int, path: Path):
    keys = [k for k in arrays if k.startswith("warm_")]
    if not keys:
        return None
    idx = []
    for k in keys:
        t = k[len("warm_"):]
        if not t.isdigit() or len(t) > 3:
            raise _bad(path, k, "unknown member")
        idx.append(int(t))
    if sorted(idx) != list(range(n)):
        raise _bad(path, "warm_*", f"a warm start needs one path per robot (warm_0..warm_{n - 1})")
    out = []
    for i in range(n):
        p = arrays[f"warm_{i}"]
        if p.dtype.kind not in "iu" or p.ndim != 2 or p.shape[1] != 2 or not 1 <= len(p) <= meta["horizon"] + 1:
            raise _bad(path, f"warm_{i}", "must be (k, 2) integer cells with 1 <= k <= horizon + 1")
        if not ((p[:, 0] >= 0) & (p[:, 0] < shape[0]) & (p[:, 1] >= 0) & (p[:, 1] < shape[1])).all():
            raise _bad(path, f"warm_{i}", "a cell lies outside the grid")
        out.append(p)
    return out


def _check_size(meta: dict, radius: np.ndarray, shape: tuple[int, int], path: Path) -> None:
    from saropt.limits import check_supervisor_size

    check_supervisor_size(meta["horizon"], shape[0] * shape[1], [float(r) for r in radius], str(path))


def load_problem_file(path: str | Path):
    """``(SupervisorProblem, warm start or None)`` from the file ``path``, checked as described
    in the module docstring; InputError naming the file and the field otherwise."""
    from saropt.formulations.problem import SupervisorProblem

    p = Path(path)
    cap = max_problem_bytes()
    arrays = _members(_read_regular(p, cap), p, cap)
    meta = _meta(arrays, p)
    _check_scalars(meta, p)
    checked = _arrays(arrays, meta, p)
    warm = _warm(arrays, meta, checked["z"].shape, len(checked["starts"]), p)
    _check_size(meta, checked["radius"], checked["z"].shape, p)
    try:
        problem = SupervisorProblem(**checked, **meta)
    except (ValueError, TypeError) as exc:
        raise InputError(f"{p}: not a valid supervisor problem ({' '.join(str(exc).split())[:160]})") from None
    return problem, warm
