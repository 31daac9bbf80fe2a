"""The simulation loop: decide, move, scan, victims (walk, health), detect, record."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from saropt.conflict import search_conflict
from saropt.controllers.base import Controller, SupervisorCall
from saropt.controllers.registry import get_controller_class
from saropt.layout import Layout, build_layout
from saropt.maps import Knowledge
from saropt.scenario import Scenario
from saropt.sensor import Sensor
from saropt.victims import health_step, walk_step

__all__ = ["Detection", "RunRecord", "SimulationError", "seed_streams", "simulate"]


class SimulationError(RuntimeError):
    """A controller asked for an illegal move (an internal error, never bad input)."""


@dataclass(frozen=True)
class Detection:
    """The first time robot ``robot`` shares a cell with victim ``victim``."""

    victim: int
    robot: int
    step: int
    health: float


@dataclass
class RunRecord:
    """Everything a run produces; :mod:`saropt.output` writes it to the output contract.

    Per-step arrays have ``steps + 1`` rows (step 0 = the start, after the first scan):
    ``positions`` ``(T+1, N, 2)``, ``certainty`` (S(k)), ``found``, ``deceased``,
    ``decision_time`` (seconds; 0 at step 0), ``conflict`` (a search conflict was
    present when this step's moves were decided), ``victim_track`` ``(T+1, V, 2)``
    and ``health_track`` ``(T+1, V)``: the victims' true cells and health.
    """

    scenario: Scenario
    layout: Layout
    positions: np.ndarray
    certainty: np.ndarray
    found: np.ndarray
    deceased: np.ndarray
    decision_time: np.ndarray
    conflict: np.ndarray
    detections: list[Detection]
    supervisor_calls: list[SupervisorCall]
    final_z: np.ndarray
    final_health: np.ndarray
    victim_positions: np.ndarray
    victim_track: np.ndarray
    health_track: np.ndarray

    @property
    def n_cells(self) -> int:
        return int(self.final_z.size)


def seed_streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for the layout, the victims' walk and the controller."""
    layout, walk, controller = np.random.SeedSequence(seed).spawn(3)
    return {"layout": np.random.default_rng(layout), "walk": np.random.default_rng(walk),
            "controller": np.random.default_rng(controller)}


def _move(paths, positions: np.ndarray, obstacles: np.ndarray, name: str) -> np.ndarray:
    new = positions.copy()
    lx, ly = obstacles.shape
    if len(paths) != len(positions):
        raise SimulationError(f"controller {name!r} returned {len(paths)} paths for {len(positions)} robots")
    for i, path in enumerate(paths):
        path = np.asarray(path, dtype=int).reshape(-1, 2)
        if len(path) == 0 or tuple(path[0]) != tuple(positions[i]):
            raise SimulationError(f"controller {name!r}: path of robot {i} does not start at its cell")
        nxt = path[1] if len(path) > 1 else path[0]
        if np.abs(nxt - positions[i]).max() > 1:
            raise SimulationError(f"controller {name!r}: robot {i} jumps to {tuple(nxt)}")
        if not (0 <= nxt[0] < lx and 0 <= nxt[1] < ly) or obstacles[nxt[0], nxt[1]]:
            raise SimulationError(f"controller {name!r}: robot {i} moves into an obstacle or off the grid")
        new[i] = nxt
    return new


def simulate(
    scn: Scenario,
    controller: Controller | None = None,
    progress: Callable[[int], None] | None = None,
    problem_sink: Callable | None = None,
) -> RunRecord:
    """Run ``scn`` for ``scn.steps`` steps with its controller (or the one given).

    ``progress`` is called with each finished step; ``problem_sink`` receives every
    supervisor problem the controller builds (for ``--dump-problems``).
    """
    rngs = seed_streams(scn.seed)
    layout = build_layout(scn, rngs["layout"])
    sensors = tuple(Sensor(float(r.perception_radius), float(r.eta)) for r in scn.robots)
    if controller is None:
        controller = get_controller_class(scn.controller)(scn, rngs["controller"])
    if problem_sink is not None and hasattr(controller, "problem_sink"):
        controller.problem_sink = problem_sink
    hm = scn.victims.health_model
    steps = scn.steps
    n = len(sensors)
    obstacles = layout.obstacles
    shape = obstacles.shape

    pos = np.array([r.start for r in scn.robots], dtype=int)
    vpos = layout.victim_pos.copy()
    health = layout.victim_health.copy()
    know = Knowledge(layout.z0, sensors)

    positions = np.zeros((steps + 1, n, 2), dtype=int)
    cert = np.zeros(steps + 1)
    found = np.zeros(steps + 1, dtype=int)
    dead = np.zeros(steps + 1, dtype=int)
    dtime = np.zeros(steps + 1)
    conflict = np.zeros(steps + 1, dtype=bool)
    vtrack = np.zeros((steps + 1, len(vpos), 2), dtype=int)
    htrack = np.zeros((steps + 1, len(vpos)))
    detections: list[Detection] = []
    detected_pairs: set[tuple[int, int]] = set()
    found_set: set[int] = set()
    frozen = np.zeros(len(vpos), dtype=bool)  # victims.health_freezes_on_detection
    calls: list[SupervisorCall] = []

    def detect(k: int) -> None:
        for i in range(n):
            hit = np.flatnonzero((vpos == pos[i]).all(axis=1)) if len(vpos) else []
            for v in hit:
                if (v, i) not in detected_pairs:
                    detected_pairs.add((v, i))
                    detections.append(Detection(int(v), i, k, float(health[v])))
                    found_set.add(int(v))
                    frozen[v] = scn.victims.health_freezes_on_detection
                know.visit(i, int(v))

    def record(k: int) -> None:
        positions[k] = pos
        cert[k] = know.global_z.size - know.global_z.sum()
        found[k] = len(found_set)
        dead[k] = int((health <= 0).sum())
        vtrack[k] = vpos
        htrack[k] = health

    # step 0: scan from the start cells
    know.scan(pos, obstacles)
    detect(0)
    know.perceive(0, pos, vpos, health)
    record(0)
    for k in range(1, steps + 1):
        conflict[k] = search_conflict(pos, sensors, shape, scn.supervisor.tau_int)
        view = know.view(k, pos, bool(conflict[k]))
        t0 = time.perf_counter()
        decision = controller.decide(view)
        dtime[k] = time.perf_counter() - t0
        if decision.supervisor is not None:
            calls.append(decision.supervisor)
        pos = _move(decision.paths, pos, obstacles, controller.name)
        know.scan(pos, obstacles)                                          # eq. 1-4
        vpos = walk_step(vpos, health > 0, obstacles, scn.victims.stay_probability, rngs["walk"])
        stepped = health_step(health, hm.alpha, hm.beta, hm.gamma, hm.critical)  # eq. 8-9
        health = np.where(frozen, health, stepped)  # detected victims keep their health
        detect(k)
        know.perceive(k, pos, vpos, health)
        record(k)
        if progress is not None:
            progress(k)
    return RunRecord(
        scenario=scn, layout=layout, positions=positions, certainty=cert, found=found,
        deceased=dead, decision_time=dtime, conflict=conflict, detections=detections,
        supervisor_calls=calls, final_z=know.global_z.copy(), final_health=health,
        victim_positions=vpos, victim_track=vtrack, health_track=htrack,
    )
