"""A run as its output files describe it: what the plots and the animation draw.

:class:`StoredRun` holds the per-step arrays of a run (robots' cells, victims'
cells and health, certainty, found / deceased counts), the world (obstacles, the
initial and final certainty maps), the sensors, the detections and the
supervisor calls.  :func:`load_run` reads it from a ``saropt solve`` output
directory alone; :meth:`StoredRun.from_record` builds the same object from an
in-memory :class:`~saropt.simulation.RunRecord`, so the PNG plots written by a
run and those drawn later from its files come from one code path.

The certainty map of every step is not stored; :meth:`StoredRun.certainty_maps`
replays it from the initial map, the trajectories and the sensors with the
simulator's own scan (eq. 1-4), and :func:`load_run` checks the replay against
the stored S(k) of every step and the stored final map.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from collections.abc import Iterator
from dataclasses import MISSING, dataclass, fields
from pathlib import Path

import numpy as np

from saropt.world.views import SupervisorCall
from saropt.errors import InputError
from saropt.limits import MAX_SENSOR_RADIUS, check_render_size
from saropt.metrics import rise_times
from saropt.world.sensor import Sensor, apply_scan
from saropt.simulation import Detection, RunRecord

__all__ = ["SCENARIO_FILE", "StoredRun", "as_run", "load_run"]

SCENARIO_FILE = "scenario.json"
_TRAJ = ("step", "robot", "x", "y")
_VICT = ("step", "victim", "x", "y", "health")
_TS = ("step", "total_certainty", "certainty_percent", "victims_found", "victims_deceased",
       "decision_time_s", "conflict")


@dataclass(frozen=True)
class StoredRun:
    """One run, as drawn by :mod:`saropt.plots` and :mod:`saropt.render`.

    Per-step arrays have ``steps + 1`` rows (row k = after step k; row 0 = the start):
    ``positions`` ``(T+1, N, 2)``, ``victim_track`` ``(T+1, V, 2)``, ``health_track``
    ``(T+1, V)``, ``certainty_total`` (S(k), cells), ``certainty_percent``, ``found``,
    ``deceased``, ``conflict``.  Maps are ``(Lx, Ly)`` indexed ``[x, y]``; certainty is
    ``c = 1 - z``.  ``sensors[i]`` is robot i's perception radius and eta.
    """

    name: str
    controller: str
    solver: str
    seed: int
    steps: int
    obstacles: np.ndarray
    initial_certainty: np.ndarray
    final_certainty: np.ndarray
    positions: np.ndarray
    victim_track: np.ndarray
    health_track: np.ndarray
    certainty_total: np.ndarray
    certainty_percent: np.ndarray
    found: np.ndarray
    deceased: np.ndarray
    conflict: np.ndarray
    sensors: tuple[Sensor, ...]
    detections: tuple[Detection, ...]
    supervisor_calls: tuple[SupervisorCall, ...]
    solver_used: bool | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """The grid's ``(Lx, Ly)``."""
        return self.obstacles.shape  # type: ignore[return-value]

    @property
    def n_robots(self) -> int:
        return self.positions.shape[1]

    @property
    def n_victims(self) -> int:
        return self.victim_track.shape[1]

    def rise_times(self) -> dict[str, int | None]:
        """First step reaching each level of :data:`saropt.metrics.RISE_LEVELS` (None: never)."""
        return rise_times(self.certainty_percent)

    def first_detections(self) -> dict[int, Detection]:
        """victim -> its first detection (earliest step; the lower robot index on a tie)."""
        first: dict[int, Detection] = {}
        for d in sorted(self.detections, key=lambda d: (d.step, d.robot)):
            first.setdefault(d.victim, d)
        return first

    def certainty_maps(self) -> Iterator[np.ndarray]:
        """The certainty map after each step, ``steps + 1`` of them (the same array, updated).

        Replays the robots' scans (:func:`saropt.world.sensor.apply_scan`, the simulator's
        eq. 1-4) from the initial map along the stored trajectories.
        """
        z = 1.0 - np.asarray(self.initial_certainty, dtype=float)
        out = np.empty_like(z)
        for k in range(self.steps + 1):
            for i, sensor in enumerate(self.sensors):
                apply_scan(z, (int(self.positions[k, i, 0]), int(self.positions[k, i, 1])), sensor)
            np.subtract(1.0, z, out=out)
            yield out

    @classmethod
    def from_record(cls, rec: RunRecord) -> StoredRun:
        """The run an in-memory record describes (what :func:`load_run` reads from its files)."""
        scn = rec.scenario
        n_vic = len(rec.final_health)
        return cls(
            name=scn.name, controller=scn.controller, solver=scn.solver, seed=scn.seed,
            steps=scn.steps, obstacles=np.asarray(rec.layout.obstacles, dtype=bool),
            initial_certainty=1.0 - rec.layout.z0, final_certainty=1.0 - rec.final_z,
            positions=np.asarray(rec.positions, dtype=int),
            victim_track=np.asarray(rec.victim_track, dtype=int).reshape(scn.steps + 1, n_vic, 2),
            health_track=np.asarray(rec.health_track, dtype=float).reshape(scn.steps + 1, n_vic),
            certainty_total=np.asarray(rec.certainty, dtype=float),
            certainty_percent=100.0 * np.asarray(rec.certainty, dtype=float) / rec.n_cells,
            found=np.asarray(rec.found, dtype=int), deceased=np.asarray(rec.deceased, dtype=int),
            conflict=np.asarray(rec.conflict, dtype=bool),
            sensors=tuple(Sensor(float(r.perception_radius), float(r.eta)) for r in scn.robots),
            detections=tuple(rec.detections), supervisor_calls=tuple(rec.supervisor_calls),
            solver_used=_solver_used(scn.controller),
        )


def _solver_used(controller: str) -> bool | None:
    """Whether the registered controller ``controller`` calls a solver (None: not registered)."""
    from saropt.checks import uses_solver
    from saropt.registry import RegistryError

    try:
        return uses_solver(controller)
    except RegistryError:
        return None


def as_run(run) -> StoredRun:
    """``run`` as a :class:`StoredRun`: a StoredRun, a :class:`~saropt.simulation.RunRecord`, a
    :class:`~saropt.api.RunResult` (anything with a ``record``), or the path of a run folder
    (read by :func:`load_run`; InputError if it is not one).  TypeError for anything else."""
    if isinstance(run, StoredRun):
        return run
    if isinstance(run, RunRecord):
        return StoredRun.from_record(run)
    if isinstance(getattr(run, "record", None), RunRecord):
        return StoredRun.from_record(run.record)
    if isinstance(run, (str, os.PathLike)):
        return load_run(run)
    raise TypeError(f"expected a RunResult, a run folder, a RunRecord or a StoredRun, not "
                    f"{type(run).__name__}")


# ---------------------------------------------------------------- reading a run directory


def _read_json(path: Path) -> dict:
    if not path.is_file():
        raise InputError(f"{path}: missing (not a `saropt solve` output directory?)")
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError) as exc:  # UnicodeDecodeError, JSONDecodeError, a 5000-digit number
        raise InputError(f"{path}: unreadable JSON ({exc.__class__.__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    return data


def _read_csv(path: Path, header: tuple[str, ...]) -> np.ndarray:
    """The numeric rows of a CSV file with exactly ``header``, as a 2-D float array."""
    if not path.is_file():
        raise InputError(f"{path}: missing (not a `saropt solve` output directory?)")
    try:
        with open(path, encoding="utf-8") as fh:
            first = fh.readline().strip()
            if tuple(first.split(",")) != header:
                raise InputError(f"{path}: header {first!r} is not {','.join(header)!r}")
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: unreadable ({exc.__class__.__name__}: {exc})") from None
    if not text.strip():
        return np.zeros((0, len(header)))
    try:
        rows = np.loadtxt(text.splitlines(), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise InputError(f"{path}: not a table of numbers ({exc})") from None
    if rows.shape[1] != len(header) or not np.isfinite(rows).all():
        raise InputError(f"{path}: every row needs {len(header)} finite numbers")
    return rows


def _grid_table(path: Path, rows: np.ndarray, steps: int, what: str) -> np.ndarray:
    """Rows ``step, index, values...`` sorted by (step, index) -> ``(steps + 1, n, values)``."""
    total = steps + 1
    if len(rows) % total:
        raise InputError(f"{path}: {len(rows)} rows do not divide into the {total} steps "
                         f"(0..{steps}) of metrics.json")
    n = len(rows) // total
    step = rows[:, 0].reshape(total, n) if n else np.zeros((total, 0))
    index = rows[:, 1].reshape(total, n) if n else np.zeros((total, 0))
    if (step != np.arange(total)[:, None]).any() or (index != np.arange(n)[None, :]).any():
        raise InputError(f"{path}: rows must run step 0..{steps}, {what} 0..{n - 1} in order")
    return rows[:, 2:].reshape(total, n, rows.shape[1] - 2)


def _sensors(run_dir: Path, n: int) -> tuple[Sensor, ...]:
    """The robots' sensors from scenario.json (or a study run's run.json)."""
    path = run_dir / SCENARIO_FILE
    if path.is_file():
        robots = _read_json(path).get("robots")
    elif (run_dir / "run.json").is_file():
        path = run_dir / "run.json"
        robots = (_read_json(path).get("scenario_data") or {}).get("robots")
    else:
        raise InputError(f"{run_dir / SCENARIO_FILE}: missing (written by `saropt solve`; "
                         "re-run the scenario to render it)")
    if not isinstance(robots, list) or len(robots) != n:
        raise InputError(f"{path}: robots must list the {n} robots of trajectories.csv")
    out = []
    for i, r in enumerate(robots):
        try:
            radius, eta = float(r["perception_radius"]), float(r["eta"])
        except (TypeError, KeyError, ValueError):
            raise InputError(f"{path}: robots[{i}] needs numbers perception_radius and "
                             "eta") from None
        if not (math.isfinite(radius) and 0 < radius <= MAX_SENSOR_RADIUS and 0 < eta <= 1):
            raise InputError(f"{path}: robots[{i}]: perception_radius in (0, {MAX_SENSOR_RADIUS:g}] "
                             "and eta in (0, 1] needed")
        out.append(Sensor(radius, eta))
    return tuple(out)


def _records(path: Path, key: str, items, cls) -> tuple:
    """``items`` (a list of JSON objects) as ``cls`` instances; unknown keys are ignored."""
    if not isinstance(items, list):
        raise InputError(f"{path}: {key} must be a list")
    names = {f.name for f in fields(cls)}
    required = [f.name for f in fields(cls)
                if f.default is MISSING and f.default_factory is MISSING]
    out = []
    for j, d in enumerate(items):
        if not isinstance(d, dict) or any(k not in d for k in required):
            raise InputError(f"{path}: {key}[{j}] needs {', '.join(required)}")
        if not isinstance(d["step"], int) or isinstance(d["step"], bool):
            raise InputError(f"{path}: {key}[{j}].step must be an integer")
        out.append(cls(**{k: v for k, v in d.items() if k in names}))
    return tuple(out)


MAX_STEPS = 100_000
"""The most steps a stored run may have (the scenario schema's limit)."""


def _check_file_sizes(run_dir: Path) -> None:
    """InputError if a file of the run is larger than the memory one run may take
    (:mod:`saropt.limits`, ``run_bytes``): it is not read."""
    from saropt.limits import LIMITS, limit_value

    cap = limit_value("run_bytes")
    for name in ("metrics.json", "timeseries.csv", "trajectories.csv", "victims.csv",
                 "final_state.npz", SCENARIO_FILE, "run.json"):
        try:
            size = (run_dir / name).stat().st_size
        except OSError:
            continue
        if size > cap:
            raise InputError(f"{run_dir / name}: {size} bytes, more than the limit {cap} "
                             f"({LIMITS['run_bytes'].variable})")


def load_run(run_dir: str | Path) -> StoredRun:
    """The run stored in ``run_dir`` (the output directory of ``saropt solve``).

    Reads metrics.json, timeseries.csv, trajectories.csv, victims.csv,
    final_state.npz and scenario.json (a study run's run.json also serves).  Raises
    :class:`~saropt.errors.InputError` naming the file when one is missing, malformed
    or inconsistent with the others.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: no such run directory")
    mpath = run_dir / "metrics.json"
    m = _read_json(mpath)
    try:
        steps = int(m["steps"])
        name, controller = str(m["scenario"]), str(m["controller"])
        solver, seed = str(m.get("solver", "")), int(m.get("seed", 0))
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{mpath}: needs scenario, controller and steps") from None
    if not 0 <= steps <= MAX_STEPS:
        raise InputError(f"{mpath}: steps must be in 0..{MAX_STEPS}")
    _check_file_sizes(run_dir)

    fpath = run_dir / "final_state.npz"
    if not fpath.is_file():
        raise InputError(f"{fpath}: missing (not a `saropt solve` output directory?)")
    if not zipfile.is_zipfile(fpath):
        raise InputError(f"{fpath}: not an .npz archive")
    try:
        with np.load(fpath, allow_pickle=False) as npz:
            obstacles = np.asarray(npz["obstacles"], dtype=bool)
            c0 = np.asarray(npz["initial_certainty"], dtype=float)
            c_end = np.asarray(npz["certainty"], dtype=float)
    except KeyError as exc:
        raise InputError(f"{fpath}: no array {exc}") from None
    except Exception as exc:  # zipfile, pickle and format errors of a corrupt file
        raise InputError(f"{fpath}: unreadable ({exc.__class__.__name__}: {exc})") from None
    if obstacles.ndim != 2 or c0.shape != obstacles.shape or c_end.shape != obstacles.shape:
        raise InputError(f"{fpath}: obstacles, initial_certainty and certainty need one 2-D shape")
    lx, ly = obstacles.shape

    tpath = run_dir / "trajectories.csv"
    pos = _grid_table(tpath, _read_csv(tpath, _TRAJ), steps, "robots").astype(int)
    if pos.shape[1] == 0:
        raise InputError(f"{tpath}: no robots")
    if (pos[..., 0] < 0).any() or (pos[..., 0] >= lx).any() or (pos[..., 1] < 0).any() \
            or (pos[..., 1] >= ly).any():
        raise InputError(f"{tpath}: a cell lies outside the {lx} x {ly} grid of final_state.npz")
    vpath = run_dir / "victims.csv"
    vic = _grid_table(vpath, _read_csv(vpath, _VICT), steps, "victims")
    vtrack, htrack = vic[..., :2].astype(int), vic[..., 2]

    spath = run_dir / "timeseries.csv"
    ts = _read_csv(spath, _TS)
    if len(ts) != steps + 1 or (ts[:, 0] != np.arange(steps + 1)).any():
        raise InputError(f"{spath}: needs one row per step 0..{steps}")

    sensors = _sensors(run_dir, pos.shape[1])
    check_render_size(steps, (lx, ly), [s.radius for s in sensors], str(run_dir))
    detections = _records(mpath, "detections", m.get("detections", []), Detection)
    calls = _records(mpath, "solver_stats", m.get("solver_stats", []), SupervisorCall)
    run = StoredRun(
        name=name, controller=controller, solver=solver, seed=seed, steps=steps,
        obstacles=obstacles, initial_certainty=c0, final_certainty=c_end, positions=pos,
        victim_track=vtrack, health_track=htrack, certainty_total=ts[:, 1],
        certainty_percent=ts[:, 2], found=ts[:, 3].astype(int), deceased=ts[:, 4].astype(int),
        conflict=ts[:, 6].astype(bool), sensors=sensors, detections=detections,
        supervisor_calls=calls, solver_used=_solver_used(controller),
    )
    _check_replay(run, run_dir)
    return run


def _check_replay(run: StoredRun, run_dir: Path) -> None:
    """The replayed certainty maps agree with timeseries.csv and final_state.npz."""
    tol = 1e-6 * max(1, run.obstacles.size)
    last = None
    for k, c in enumerate(run.certainty_maps()):
        if abs(float(c.sum()) - run.certainty_total[k]) > tol:
            raise InputError(f"{run_dir / 'timeseries.csv'}: total_certainty at step {k} does not "
                             "match the scans along trajectories.csv (files of different runs?)")
        last = c
    if last is not None and np.abs(last - run.final_certainty).max() > 1e-6:
        raise InputError(f"{run_dir / 'final_state.npz'}: the final certainty map does not match "
                         "the scans along trajectories.csv (files of different runs?)")
