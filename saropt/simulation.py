"""The simulation: decide, move, scan, victims move and decay, detect, record.

:class:`Simulation` is the physics of one run, one step at a time (move, scan,
victims' walk and health, detection, perception); it holds no controller.
:func:`simulate` drives it with a controller for ``scenario.steps`` steps and
records a :class:`RunRecord`; :mod:`saropt.env` drives the same class from
PettingZoo / Gymnasium actions.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from saropt.errors import InputError, InternalError
from saropt.world.conflict import search_conflict
from saropt.controllers.base import Controller, MissionView, SupervisorCall
from saropt.world.grid import NEIGHBOURS
from saropt.world.layout import Layout, build_layout
from saropt.world.maps import Knowledge
from saropt.world.scenario import Scenario
from saropt.world.sensor import ScanPlans, Sensor
from saropt.world.victims import HealthTrajectory, ReferenceWalk, VictimWalk, health_step

__all__ = [
    "MOVES",
    "Detection",
    "RunRecord",
    "Simulation",
    "SimulationError",
    "StepResult",
    "seed_streams",
    "simulate",
]

#: The 9 moves of a robot per step (section 2.2), as ``(dx, dy)``: index 0 stays,
#: 1..8 are the 8 neighbours in the order of :data:`saropt.world.grid.NEIGHBOURS`.
MOVES = np.vstack([np.zeros((1, 2), dtype=int), NEIGHBOURS])
MOVES.setflags(write=False)


class SimulationError(InternalError):
    """A controller asked for an illegal move (an internal error, never bad input)."""


@dataclass(frozen=True)
class Detection:
    """The first time robot ``robot`` shares a cell with victim ``victim``."""

    victim: int
    robot: int
    step: int
    health: float


@dataclass(frozen=True)
class StepResult:
    """What one call of :meth:`Simulation.step` changed.

    ``detections``: the new (victim, robot) detections of this step, in robot order;
    ``newly_found``: the victims no robot had detected before this step, ascending.
    """

    step: int
    detections: tuple[Detection, ...]
    newly_found: tuple[int, ...]


@dataclass
class RunRecord:
    """Everything a run produces; :mod:`saropt.output` writes it to the output contract.

    Per-step arrays have ``steps + 1`` rows (step 0 = the start, after the first scan):
    ``positions`` ``(T+1, N, 2)``, ``certainty`` (S(k)), ``found``, ``deceased``,
    ``decision_time`` (wall-clock seconds; 0 at step 0), ``decision_cpu`` (the same in
    CPU seconds of this process, ``time.process_time``: the time it waited for a core
    on a loaded machine does not count), ``conflict`` (a search conflict was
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
    decision_cpu: np.ndarray | None = None

    @property
    def n_cells(self) -> int:
        return int(self.final_z.size)


def seed_streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for the layout, the victims' walk and the controller."""
    layout, walk, controller = np.random.SeedSequence(seed).spawn(3)
    return {"layout": np.random.default_rng(layout), "walk": np.random.default_rng(walk),
            "controller": np.random.default_rng(controller)}


class _MaskRows(dict):
    """Row ``cell`` of an ``(Lx * Ly, 9)`` int8 table of legal moves, by flat cell, each
    taken from the table once."""

    __slots__ = ("table",)

    def __init__(self, table: np.ndarray) -> None:
        super().__init__()
        self.table = table

    def __missing__(self, cell: int) -> np.ndarray:
        row = self[cell] = self.table[cell]
        return row


class Simulation:
    """The world of one run, advanced one step at a time; the only copy of the physics.

    After :meth:`reset` the world is at step 0: robots at their start cells, the
    layout drawn from the seed's ``"layout"`` stream, the first scan done.  Each
    :meth:`step` (or :meth:`step_moves`, :meth:`step_paths`) then

    1. moves every robot to its next cell (an 8-neighbour or its own cell, free),
    2. lets every robot scan from its new cell (eq. 1-4; W learns the obstacles seen),
    3. moves the living victims one random-walk step (section 2.3, ``"walk"`` stream)
       and updates their health (eq. 5-6); a victim's health stays as it was at its
       first detection when ``victims.health_freezes_on_detection`` (the default),
    4. detects the victims that share a cell with a robot, and
    5. records the victims inside each perception field in V and V_i.

    The controller's generator (``controller_rng``, the seed's third stream) is
    handed out, never used here; ``walk_rng`` belongs to the victims' walk, which
    draws its numbers some steps ahead (:class:`VictimWalk`; the same numbers, in the
    same order, as one draw per step).  Read the state through the attributes
    ``step_count``, ``positions`` ``(N, 2)``, ``victim_positions`` ``(V, 2)``,
    ``victim_health`` ``(V,)``, ``knowledge`` (the maps), ``detections``,
    ``found`` (victims detected so far), and the methods :meth:`view`,
    :meth:`total_certainty`, :meth:`local_certainty`, :meth:`legal_moves`
    (:meth:`legal_masks`), and ``cells`` (the robots' cells, flat; ``cell_list`` as ints).
    The arrays are replaced, not modified, on every step, except the maps in
    ``knowledge``, which change in place.

    Internally cells are also flat indices ``x * Ly + y``, and steps 2, 3 and 5 run
    vectorised (:meth:`Knowledge.scan`, :class:`VictimWalk`,
    :meth:`Knowledge.perceive_cells`), the health of step 3 by
    :class:`HealthTrajectory` (some steps ahead).  ``reference=True`` runs the plain
    versions instead (:meth:`Knowledge.scan_reference`, :func:`walk_step` by
    :class:`ReferenceWalk`, :func:`health_step` once a step, :meth:`Knowledge.perceive`):
    the same numbers, slower; the tests compare the two.
    """

    def __init__(self, scenario: Scenario, seed: int | None = None,
                 reference: bool = False) -> None:
        self.scenario = scenario
        self.reference = bool(reference)
        self.sensors = tuple(Sensor(float(r.perception_radius), float(r.eta))
                             for r in scenario.robots)
        self.starts = np.array([r.start for r in scenario.robots], dtype=int)
        self._plans: ScanPlans | None = None
        hm = scenario.victims.health_model
        self._health_model = tuple(float(v) for v in (hm.alpha, hm.beta, hm.gamma, hm.critical))
        self.reset(seed)

    # ------------------------------------------------------------------ state
    @property
    def n_robots(self) -> int:
        return len(self.sensors)

    @property
    def n_victims(self) -> int:
        return len(self.victim_health)

    @property
    def shape(self) -> tuple[int, int]:
        return self.obstacles.shape  # type: ignore[return-value]

    @property
    def cells(self) -> np.ndarray:
        """``(N,)``: the robots' cells as flat indices ``x * Ly + y`` (replaced on every step)."""
        return self._cells

    @property
    def cell_list(self) -> list[int]:
        """:attr:`cells` as a list of Python ints (replaced on every step)."""
        return self._cell_list

    @property
    def positions(self) -> np.ndarray:
        """``(N, 2)``: the robots' cells (replaced on every step)."""
        if self._positions is None:
            self._positions = self._xy[self._cells]
        return self._positions

    @property
    def victim_positions(self) -> np.ndarray:
        """``(V, 2)``: the victims' cells (replaced on every step)."""
        if self._victim_positions is None:
            self._victim_positions = self._walk.positions
        return self._victim_positions

    def reset(self, seed: int | None = None) -> None:
        """Start again at step 0 from ``seed`` (default: the scenario's seed)."""
        self.seed = self.scenario.seed if seed is None else int(seed)
        rngs = seed_streams(self.seed)
        self.layout = build_layout(self.scenario, rngs["layout"])
        self.walk_rng = rngs["walk"]
        self.controller_rng = rngs["controller"]
        self.obstacles = self.layout.obstacles
        lx, ly = self.shape
        if self._plans is None or self._plans.shape != (lx, ly):
            self._plans = ScanPlans(self.sensors, (lx, ly))    # per grid, kept over episodes
            cells = np.arange(lx * ly)
            self._xy = np.stack([cells // ly, cells % ly], axis=1)
            self._xy.setflags(write=False)
        self.step_count = 0
        self._positions = self.starts.copy()
        self._cells = self.starts[:, 0] * ly + self.starts[:, 1]
        self._cell_list = self._cells.tolist()
        self._legal_table = self._move_table()
        self._legal_flat = self._legal_table.reshape(lx * ly, 9)
        self._legal_int8 = self._legal_flat.view(np.int8)
        self._mask_rows = _MaskRows(self._legal_int8)
        # by 9 * cell + move: the next cell, and whether the move is illegal (so: stay)
        self._next_by_move = self._next_table().reshape(-1)
        self._illegal_by_move = ~self._legal_flat.reshape(-1)
        self._legal_now: np.ndarray | None = None
        self._victim_positions = self.layout.victim_pos.copy()
        self.victim_health = self.layout.victim_health.copy()
        self._health = HealthTrajectory(self.victim_health, *self._health_model)
        walk = ReferenceWalk if self.reference else VictimWalk
        self._walk = walk(self.obstacles, self._victim_positions,
                          self.scenario.victims.stay_probability, self.walk_rng, self._xy)
        self.knowledge = Knowledge(self.layout.z0, self.sensors, self._plans, self.reference)
        self.detections: list[Detection] = []
        self._pairs: set[tuple[int, int]] = set()
        self.found: set[int] = set()
        self._frozen = np.zeros(len(self.victim_health), dtype=bool)  # health fixed since detection
        self._sense()

    def view(self) -> MissionView:
        """What a controller may read to decide the moves of step ``step_count + 1``.

        ``conflict`` is the search-conflict indicator at the current cells (section 3.2).
        """
        conflict = search_conflict(self.positions, self.sensors, self.shape,
                                   self.scenario.supervisor.tau_int)
        return self.knowledge.view(self.step_count + 1, self.positions, conflict)

    def total_certainty(self) -> float:
        """S(k): the sum over the cells of the global scan certainty C."""
        z = self.knowledge.global_z
        return float(z.size - z.sum())

    def local_certainty(self) -> np.ndarray:
        """``(N,)``: the sum over the cells of each robot's own scan certainty C_i."""
        z = self.knowledge.local_z
        return z.shape[1] * z.shape[2] - z.sum(axis=(1, 2))

    def deceased(self) -> int:
        """How many victims have health 0."""
        return int((self.victim_health <= 0).sum())

    def legal_moves(self) -> np.ndarray:
        """``(N, 9)`` bool: which of :data:`MOVES` each robot may take now (stay always).

        Computed once per step (read-only).
        """
        if self._legal_now is None:
            legal = self._legal_flat[self._cells]
            legal.setflags(write=False)
            self._legal_now = legal
        return self._legal_now

    def legal_masks(self) -> list[np.ndarray]:
        """Per robot, :meth:`legal_moves` as an int8 ``(9,)`` read-only array (1 = legal; one
        array per cell, handed out again whenever a robot stands there)."""
        rows = self._mask_rows
        return [rows[c] for c in self._cell_list]

    def _move_table(self) -> np.ndarray:
        """``(Lx, Ly, 9)`` bool: move j from cell (x, y) stays inside the grid and off obstacles."""
        lx, ly = self.shape
        free = np.zeros((lx + 2, ly + 2), dtype=bool)
        free[1:-1, 1:-1] = ~self.obstacles
        table = np.stack([free[1 + dx:1 + dx + lx, 1 + dy:1 + dy + ly] for dx, dy in MOVES.tolist()],
                         axis=-1)
        table[..., 0] = True
        table.setflags(write=False)
        return table

    def _next_table(self) -> np.ndarray:
        """``(Lx * Ly, 9)`` int: the flat cell that move j leads to from each flat cell
        (the cell itself if the move is illegal)."""
        lx, ly = self.shape
        cells = np.arange(lx * ly)[:, None]
        table = np.where(self._legal_flat, cells + MOVES @ np.array([ly, 1]), cells)
        table.setflags(write=False)
        return table

    # ------------------------------------------------------------------ stepping
    def step(self, cells: np.ndarray) -> StepResult:
        """Advance one step with every robot's next cell ``cells`` ``(N, 2)``.

        SimulationError if a cell is more than one move away, off the grid or an obstacle.
        """
        cells = np.array(cells, dtype=int).reshape(self.n_robots, 2)
        lx, ly = self.shape
        if np.abs(cells - self.positions).max(initial=0) > 1:
            i = int(np.flatnonzero(np.abs(cells - self.positions).max(axis=1) > 1)[0])
            raise SimulationError(f"robot {i} jumps to {tuple(cells[i].tolist())}")
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < lx) & (cells[:, 1] >= 0) & (cells[:, 1] < ly)
        if not inside.all() or self.obstacles[cells[:, 0], cells[:, 1]].any():
            raise SimulationError("a robot moves into an obstacle or off the grid")
        return self._advance(cells[:, 0] * ly + cells[:, 1])

    def step_moves(self, moves: Sequence[int] | np.ndarray, check: bool = True
                   ) -> tuple[StepResult, np.ndarray]:
        """Advance one step with one index into :data:`MOVES` per robot.

        A move off the grid or into an obstacle is replaced by staying.  Returns the
        step's result and the ``(N,)`` bool array of the moves that were illegal.
        ValueError for an index outside ``0..8`` (``check=False``: the caller has
        checked that every index is an int in ``0..8``).
        """
        if check:
            m = np.asarray(moves, dtype=np.intp)
            if m.shape != (self.n_robots,):
                raise InputError(f"one move per robot needed ({self.n_robots}), got shape {m.shape}")
            if m.min() < 0 or m.max() > 8:
                raise InputError(f"moves must be integers in 0..8, got {m.tolist()}")
            moves = m.tolist()
        at = np.array([9 * c + j for c, j in zip(self._cell_list, moves)])
        return self._advance(self._next_by_move[at]), self._illegal_by_move[at]

    def step_paths(self, paths: Sequence[np.ndarray], name: str = "controller") -> StepResult:
        """Advance one step with a controller's paths: robot i goes to ``paths[i][1]``.

        A one-cell path keeps the robot in place.  SimulationError (naming the
        controller ``name``) for a wrong number of paths, a path that does not start
        at the robot's cell, or an illegal next cell.
        """
        pos = self.positions
        if len(paths) != len(pos):
            raise SimulationError(f"controller {name!r} returned {len(paths)} paths for {len(pos)} robots")
        cells = pos.copy()
        lx, ly = self.shape
        for i, path in enumerate(paths):
            path = np.asarray(path, dtype=int).reshape(-1, 2)
            if len(path) == 0 or tuple(path[0]) != tuple(pos[i]):
                raise SimulationError(f"controller {name!r}: path of robot {i} does not start at its cell")
            nxt = path[1] if len(path) > 1 else path[0]
            if np.abs(nxt - pos[i]).max() > 1:
                raise SimulationError(f"controller {name!r}: robot {i} jumps to {tuple(nxt.tolist())}")
            if not (0 <= nxt[0] < lx and 0 <= nxt[1] < ly) or self.obstacles[nxt[0], nxt[1]]:
                raise SimulationError(f"controller {name!r}: robot {i} moves into an obstacle or off the grid")
            cells[i] = nxt
        return self._advance(cells[:, 0] * ly + cells[:, 1])

    def _advance(self, cells: np.ndarray) -> StepResult:
        """Steps 1-5 of the class docstring for legal next cells ``(N,)`` (flat, ``x * Ly + y``)."""
        self.step_count += 1
        self._cells = cells
        self._cell_list = cells.tolist()
        self._positions = None
        self._legal_now = None
        self.knowledge.scan(self._cell_list, self.obstacles)                          # eq. 1-4
        health = self.victim_health
        self._walk.step(health.astype(bool))          # section 2.3; alive: health > 0 (never < 0)
        self._victim_positions = None
        if self.reference:
            stepped = health_step(health, *self._health_model)                        # eq. 5-6
        else:
            stepped = self._health.next()
        if self.found:
            np.putmask(stepped, self._frozen, health)
        self.victim_health = stepped
        return self._detect_and_perceive()

    def _sense(self) -> StepResult:
        """Step 0: scan from the start cells, detect, perceive."""
        self.knowledge.scan(self._cell_list, self.obstacles)                          # eq. 1-4
        return self._detect_and_perceive()

    def _detect_and_perceive(self) -> StepResult:
        """Steps 4-5: V and V_i from the perception fields; detections at shared cells."""
        k = self.step_count
        walk = self._walk
        robots, victims = self.knowledge.perceive_cells(
            k, self._cells, walk.cells, self.victim_health, walk.occupied(self._cells))
        if not len(robots):
            return StepResult(k, (), ())
        return self._detect(k, robots, victims)

    def _detect(self, k: int, robots: np.ndarray, victims: np.ndarray) -> StepResult:
        """Step 4 for the (robot, victim) pairs that share a cell (robot-major): the new
        detections, the victims found for the first time, and V_i keeping them."""
        new: list[Detection] = []
        newly: list[int] = []
        for i, v in zip(robots.tolist(), victims.tolist()):
            if (v, i) not in self._pairs:
                self._pairs.add((v, i))
                new.append(Detection(v, i, k, float(self.victim_health[v])))
                if v not in self.found:
                    self.found.add(v)
                    newly.append(v)
                    self._frozen[v] = self.scenario.victims.health_freezes_on_detection
            self.knowledge.visit(i, v)
        self.detections.extend(new)
        return StepResult(k, tuple(new), tuple(sorted(newly)))


def simulate(
    scn: Scenario,
    controller: Controller | None = None,
    progress: Callable[[int], None] | None = None,
    problem_sink: Callable | None = None,
    solver=None,
) -> RunRecord:
    """Run ``scn`` for ``scn.steps`` steps with its controller (or the one given).

    ``controller`` and ``solver`` may be instances, classes, registry names or
    ``"module:Class"`` strings (None: the scenario's).

    ``progress`` is called with each finished step; ``problem_sink`` receives every
    supervisor problem the controller builds (for ``--dump-problems``).
    """
    sim = Simulation(scn)
    if not isinstance(controller, Controller):
        from saropt.registry import build_controller

        controller = build_controller(scn, sim.controller_rng, controller, solver)
    if problem_sink is not None and hasattr(controller, "problem_sink"):
        controller.problem_sink = problem_sink
    steps, n, nv = scn.steps, sim.n_robots, sim.n_victims

    positions = np.zeros((steps + 1, n, 2), dtype=int)
    cert = np.zeros(steps + 1)
    found = np.zeros(steps + 1, dtype=int)
    dead = np.zeros(steps + 1, dtype=int)
    dtime = np.zeros(steps + 1)
    dcpu = np.zeros(steps + 1)
    conflict = np.zeros(steps + 1, dtype=bool)
    vtrack = np.zeros((steps + 1, nv, 2), dtype=int)
    htrack = np.zeros((steps + 1, nv))
    calls: list[SupervisorCall] = []

    def record(k: int) -> None:
        positions[k] = sim.positions
        cert[k] = sim.total_certainty()
        found[k] = len(sim.found)
        dead[k] = sim.deceased()
        vtrack[k] = sim.victim_positions
        htrack[k] = sim.victim_health

    record(0)
    for k in range(1, steps + 1):
        view = sim.view()
        conflict[k] = view.conflict
        t0, c0 = time.perf_counter(), time.process_time()
        decision = controller.decide(view)
        dtime[k] = time.perf_counter() - t0
        dcpu[k] = time.process_time() - c0
        if decision.supervisor is not None:
            calls.append(decision.supervisor)
        sim.step_paths(decision.paths, controller.name)
        record(k)
        if progress is not None:
            progress(k)
    return RunRecord(
        scenario=scn, layout=sim.layout, positions=positions, certainty=cert, found=found,
        deceased=dead, decision_time=dtime, conflict=conflict, detections=list(sim.detections),
        supervisor_calls=calls, final_z=sim.knowledge.global_z.copy(),
        final_health=sim.victim_health, victim_positions=sim.victim_positions,
        victim_track=vtrack, health_track=htrack, decision_cpu=dcpu,
    )
