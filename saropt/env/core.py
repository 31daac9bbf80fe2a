"""The environment's logic, shared by the PettingZoo and the Gymnasium API: numpy only.

:class:`EnvCore` drives one :class:`saropt.simulation.Simulation` (the only copy of
the physics) with move indices, and turns its state into observations, rewards,
the end of an episode and images.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from saropt.env.config import CHANNELS, EnvConfig
from saropt.env.egocentric import EgoWindow
from saropt.env.render import render_rgb
from saropt.errors import InputError
from saropt.world.scenario import Scenario, default_scenario, load_scenario
from saropt.simulation import Simulation, StepResult

__all__ = ["EnvCore", "EpisodeSeeds", "agent_names", "as_scenario"]

_FIRST = np.zeros(1, dtype=np.intp)         # one segment from index 0, for np.add.reduceat


def as_scenario(scenario: Scenario | str | Path | None) -> Scenario:
    """A Scenario, a scenario file, or None for the built-in default (40 x 25, 2 robots)."""
    if scenario is None:
        return default_scenario()
    if isinstance(scenario, Scenario):
        return scenario
    return load_scenario(scenario)


def agent_names(n: int) -> tuple[str, ...]:
    """The agents of an ``n``-robot scenario: ``robot_0`` ... ``robot_{n-1}``, in robot order."""
    return tuple(f"robot_{i}" for i in range(n))


class EpisodeSeeds:
    """Which seed each episode's world is built from, given the ``seed`` of ``reset``.

    - ``reset(seed=s)``: the episode uses ``s`` (so ``s`` equal to the scenario's seed
      reproduces ``saropt solve``), and re-seeds the generator of later episodes;
    - ``reset()`` on a fresh environment: the scenario's own seed (deterministic by
      default) and the generator of later episodes seeded from it;
    - ``reset()`` afterwards: a new seed drawn from that generator, so successive
      episodes differ but the sequence is reproducible.
    """

    def __init__(self, default: int) -> None:
        self.default = int(default)
        self.rng: np.random.Generator | None = None

    def next(self, seed: int | None) -> int:
        if seed is None and self.rng is not None:
            return int(self.rng.integers(0, 2**31 - 1))
        chosen = self.default if seed is None else int(seed)
        self.rng = np.random.default_rng(chosen)
        return chosen


class EnvCore:
    """Move indices in, observations / rewards / episode end out, for every robot at once.

    Observations are ``(N, C, Lx, Ly)`` float32 in [0, 1], C the configured channels
    (:class:`saropt.env.config.EnvConfig`); rewards ``(N,)`` float per
    :class:`saropt.env.config.RewardConfig`.  The simulation is reachable as ``sim``.

    The observations live in one buffer per episode that :meth:`step` updates where
    the step changed it (the scanned cells, the obstacles first seen, the victim and
    robot marks); :meth:`observe` hands out read-only views of it, or copies with
    ``EnvConfig.copy_observations``.  :meth:`observe_reference` builds the same arrays
    from scratch (``reference=True`` uses it, and the simulation's plain
    implementations, throughout; the tests compare the two).
    """

    def __init__(self, scenario: Scenario | str | Path | None = None,
                 config: EnvConfig | None = None, reference: bool = False) -> None:
        self.scenario = as_scenario(scenario)
        self.config = config if config is not None else EnvConfig()
        self.reference = bool(reference)
        self.max_steps = self.config.max_steps or self.scenario.steps
        if self.max_steps < 1:
            raise InputError("the environment needs at least one step: the scenario has steps: 0 "
                             "and EnvConfig.max_steps is not set")
        self.sim = Simulation(self.scenario, reference=self.reference)
        self.n = self.sim.n_robots
        self.agents = agent_names(self.n)
        lx, ly = self.sim.shape
        self.ego = (None if self.config.obs_radius is None
                    else EgoWindow((lx, ly), self.config.obs_radius, self.config.channels))
        self.obs_shape = (len(self.config.channels), lx, ly) if self.ego is None else self.ego.obs_shape
        self._chan = {name: self.config.channels.index(name) for name in CHANNELS
                      if name in self.config.channels}
        self._sparse = [self._chan[c] for c in ("victims", "health", "robots") if c in self._chan]
        self.episode = 0
        self._end_when_found = self.config.terminate_when_all_found
        self._copy = self.config.copy_observations
        self._reward = r = self.config.reward
        self._own_scope = r.certainty_scope == "own"
        self._unit_weight = r.certainty_weight == 1.0
        self._penalty = bool(r.illegal_move_penalty)
        self._arange = np.arange(self.n)
        self._compiled = None
        self._windows_now: np.ndarray | None = None      # the windows the compiled step made
        if self.config.kernels == "numba" and not self.reference:
            from saropt.env.compiled import CompiledStep
            self._compiled = CompiledStep(self.config.channels, self.config.obs_radius)
        #: observe() makes new egocentric windows by the kernels at every call
        self.fresh_windows = self._compiled is not None and self.ego is not None
        self._buffers()
        self._start_episode()

    def _buffers(self) -> None:
        """The index tables of the observation buffer's updates (flat indices into it).

        The buffer holds every robot's full maps ``(N, C, Lx + 2p, Ly + 2p)``, with a
        border of ``p`` cells (the window's radius for egocentric observations, else 0)
        that reads as outside the grid; ``_pad[cell]`` is the place of a flat grid cell
        in one channel's plane, and an egocentric window is one ``take`` of it."""
        n, ch = self.n, self._chan
        c = len(self.config.channels)
        lx, ly = self.sim.shape
        p = self.config.obs_radius or 0
        size = (lx + 2 * p) * (ly + 2 * p)
        self._plane = size
        cells = np.arange(lx * ly)
        self._pad = ((cells // ly + p) * (ly + 2 * p) + cells % ly + p) if p else None
        self._row = np.arange(n) * (c * size)               # where robot i's observation starts
        self._loc = None
        if "uncertainty" in ch:
            # robot-major cell i * Lx * Ly + cell of local_z -> its place in the buffer
            robot = np.repeat(np.arange(n), lx * ly)
            place = np.tile(cells if not p else self._pad, n)
            self._loc = robot * (c * size) + ch["uncertainty"] * size + place
        if p:
            w = 2 * p + 1
            d = (np.arange(w) - p)
            window = (d[:, None] * (ly + 2 * p) + d[None, :]).reshape(-1)      # (W * W,)
            self._window = (self._row[:, None, None] + (np.arange(c) * size)[None, :, None]
                            + window[None, None, :]).reshape(n, -1)
        # flat index of (robot i, channel, cell 0), (N, 1)
        at = {name: (self._row + k * size)[:, None] for name, k in ch.items()}
        self._obstacle_offset = at.get("obstacles")
        # the victim and health marks: flat index of (robot i, the first of the two channels
        # observed, cell 0), and how far each of them lies after that one (None: not observed)
        marks = {name: ch[name] for name in ("victims", "health") if name in ch}
        first = min(marks.values(), default=None)
        self._mark_offset = None if first is None else self._row + first * size
        self._mark_shifts = tuple(None if name not in marks else (marks[name] - first) * size
                                  for name in ("victims", "health"))
        self._records: tuple | None = None     # the victim records the marks come from
        self._robot_offset = at.get("robots")
        # robot j's mark in robot i's observation when no two robots share a cell
        self._robot_marks = np.full((n, n), 0.5, dtype=np.float32)
        np.fill_diagonal(self._robot_marks, 1.0)
        self._obs_know, self._obs_step = None, -1          # the knowledge and step the buffer shows
        none = np.zeros(0, dtype=np.intp)
        self._marked = (none, none)                         # victim / health, robot marks set now

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int) -> None:
        """A new episode: the world rebuilt from ``seed``, at step 0."""
        self.sim.reset(seed)
        self._start_episode()

    def _start_episode(self) -> None:
        self.episode += 1
        self._windows_now = None
        self._own = self.sim.local_certainty()
        self._team = self.sim.total_certainty()
        self._rebuild()

    def step(self, moves, check: bool = True) -> tuple[np.ndarray, bool, bool, np.ndarray, StepResult]:
        """One step with a move index per robot: ``(rewards, terminated, truncated, illegal, result)``.

        An illegal move (off the grid or into an obstacle) is replaced by staying;
        ``check`` as in :meth:`saropt.simulation.Simulation.step_moves`.
        """
        sim = self.sim
        if self._compiled is not None:
            if check:
                moves = self._checked(moves)
            if self.ego is not None:
                result, illegal, gain, self._windows_now = self._compiled.step_windows(sim, moves)
            else:
                result, illegal, gain = self._compiled.step_moves(sim, moves)
        else:
            result, illegal = sim.step_moves(moves, check)
            gain = None
        rewards, terminated, truncated = self._outcome(gain, result, illegal)
        if self._compiled is not None and self.ego is not None:
            self._obs_know = None                      # windows by the kernel; buffer rebuilt if asked
        else:
            self._update()
        return rewards, terminated, truncated, illegal, result

    def step_windows(self, moves: list[int]
                     ) -> tuple[np.ndarray, bool, bool, np.ndarray, np.ndarray]:
        """:meth:`step` with the kernels and the egocentric window (``fresh_windows``),
        ``moves`` unchecked: ``(rewards, terminated, truncated, illegal, windows)``, the
        windows ``(N, C, W, W)`` those :meth:`observe` returns now (a new array; it cuts
        them again if called)."""
        sim = self.sim
        result, illegal, gain, windows = self._compiled.step_windows(sim, moves)
        rewards, terminated, truncated = self._outcome(gain, result, illegal)
        self._windows_now = self._obs_know = None       # the buffer is rebuilt if asked
        return rewards, terminated, truncated, illegal, windows

    def _outcome(self, gain: np.ndarray | None, result: StepResult, illegal: np.ndarray
                 ) -> tuple[np.ndarray, bool, bool]:
        """``(rewards, terminated, truncated)`` of the step just done; ``gain``: the
        kernels' scan gain (None: none)."""
        r, sim = self._reward, self.sim
        rewards = self._gain(gain if self._own_scope else None)
        if not self._unit_weight:
            rewards = r.certainty_weight * rewards
        if result.newly_found and r.victim_bonus:
            finders = [d.robot for d in result.detections
                       if d.victim in result.newly_found and d.health > 0]
            if finders:     # the bonus times each robot's count, as the vector envs add it
                rewards = rewards + r.victim_bonus * np.bincount(finders, minlength=len(rewards))
        if self._penalty:
            rewards -= r.illegal_move_penalty * illegal
        nv = len(sim.victim_health)
        terminated = bool(self._end_when_found and nv and len(sim.found) == nv)
        return rewards, terminated, sim.step_count >= self.max_steps and not terminated

    def _gain(self, scanned: np.ndarray | None) -> np.ndarray:
        """``(N,)``: the certainty gained in the step just done (``gain_i`` of
        :class:`saropt.env.config.RewardConfig`); ``scanned``: the kernels' scan gain."""
        sim = self.sim
        if scanned is not None:
            return scanned
        if not self._own_scope:
            team = sim.total_certainty()
            gain = np.full(self.n, team - self._team)
            self._team = team
            return gain
        scan = sim.knowledge.last_scan
        if scan is not None and self.n == 1:           # summed as for N > 1 (and the vector envs)
            return np.add.reduceat(scan[1] - scan[2], _FIRST)
        gain = sim.knowledge.scan_gain()                # C_i gained, from the scanned cells
        if gain is None:                                # reference: the maps' sums
            own = sim.local_certainty()
            gain = own - self._own
            self._own = own
        return gain

    def _checked(self, moves) -> list[int]:
        """``moves`` checked as :meth:`saropt.simulation.Simulation.step_moves` checks them."""
        m = np.asarray(moves, dtype=np.intp)
        if m.shape != (self.n,):
            raise InputError(f"one move per robot needed ({self.n}), got shape {m.shape}")
        if m.min() < 0 or m.max() > 8:
            raise InputError(f"moves must be integers in 0..8, got {m.tolist()}")
        return m.tolist()

    def terminated(self) -> bool:
        """Every victim has been found (if configured, and only for a scenario with victims)."""
        nv = self.sim.n_victims
        return bool(self.config.terminate_when_all_found and nv and len(self.sim.found) == nv)

    def truncated(self) -> bool:
        """``max_steps`` steps are done and the episode has not terminated."""
        return self.sim.step_count >= self.max_steps and not self.terminated()

    # ------------------------------------------------------------------ observations
    def observe(self, robot: int | None = None) -> np.ndarray:
        """Every robot's observation ``(N, C, Lx, Ly)``, or ``(C, Lx, Ly)`` of robot ``robot``
        only: a read-only view of the buffer, or a new array with
        ``EnvConfig.copy_observations``; with ``EnvConfig.obs_radius``, the egocentric
        windows ``(N, C, W, W)`` (``(C, W, W)``), a new array."""
        if self.reference:
            return self.observe_reference(robot)
        if self._compiled is not None and self.ego is not None:
            windows = self._compiled_windows()
            return windows if robot is None else windows[robot]
        self._sync()
        if self.ego is not None:
            windows = self._windows()
            return windows if robot is None else windows[robot]
        if self.config.copy_observations:
            return (self._buf if robot is None else self._buf[robot]).copy()
        return self._all if robot is None else self._views[robot]

    def observations(self) -> tuple[np.ndarray, ...]:
        """Every robot's observation ``(C, Lx, Ly)``, in robot order (as :meth:`observe`)."""
        if self.reference:
            return tuple(self.observe_reference())
        if self._compiled is not None and self.ego is not None:
            return tuple(self._compiled_windows())
        sim = self.sim
        if sim.knowledge is not self._obs_know or sim.step_count != self._obs_step:
            self._rebuild()
        if self.ego is not None:
            return tuple(self._windows())
        if self._copy:
            return tuple(self._buf.copy())
        return self._views

    def _compiled_windows(self) -> np.ndarray:
        """The kernels' windows ``(N, C, W, W)`` of now (a new array): those the last step
        made, on the first call after it, else cut again."""
        windows, self._windows_now = self._windows_now, None
        return windows if windows is not None else self._compiled.windows(self.sim)

    def _windows(self) -> np.ndarray:
        """The egocentric windows ``(N, C, W, W)`` cut from the bordered buffer (a new array)."""
        at = self._window + self._pad[self.sim.cells][:, None]
        return self._flat.take(at).reshape(self.n, *self.obs_shape)

    def _sync(self) -> None:
        sim = self.sim
        if sim.knowledge is not self._obs_know or sim.step_count != self._obs_step:
            self._rebuild()

    def observe_reference(self, robot: int | None = None) -> np.ndarray:
        """A new float32 array: every robot's observation ``(N, C, Lx, Ly)``, or ``(C, Lx, Ly)``
        of robot ``robot`` only, built from the maps (the reference of :meth:`observe`; with
        ``EnvConfig.obs_radius``, the egocentric windows of :mod:`saropt.env.egocentric`)."""
        if self.ego is not None:
            return self._observe_window(robot)
        return self._full_maps(robot)

    def _full_maps(self, robot: int | None = None) -> np.ndarray:
        """A new float32 array: the full maps ``(N, C, Lx, Ly)`` (``(C, Lx, Ly)`` of ``robot``)."""
        sim, know, ch = self.sim, self.sim.knowledge, self._chan
        if robot is None:
            rows, z, known = self._arange, know.local_z, know.local_known
        else:
            rows = np.array([robot])
            z, known = know.local_z[rows], know.local_known[rows]
        out = np.empty((len(rows), len(self.config.channels), *sim.shape), dtype=np.float32)
        for c in self._sparse:           # every channel is written once: zeros, then the marks
            out[:, c] = 0.0
        if "uncertainty" in ch:
            out[:, ch["uncertainty"]] = z
        if "obstacles" in ch:
            out[:, ch["obstacles"]] = know.occupancy
        if "victims" in ch or "health" in ch:
            j, victims = np.nonzero(known)
            if len(j):
                who = j if robot is None else rows[j]
                x, y = know.seen_pos[who, victims].T
                if "victims" in ch:
                    out[j, ch["victims"], x, y] = 1.0
                if "health" in ch:
                    out[j, ch["health"], x, y] = know.seen_health[who, victims] / 100.0
        if "robots" in ch:
            c = ch["robots"]
            px, py = sim.positions.T
            out[:, c, px, py] = 0.5
            out[np.arange(len(rows)), c, px[rows], py[rows]] = 1.0
        return out if robot is None else out[0]

    def _observe_window(self, robot: int | None) -> np.ndarray:
        """The egocentric windows ``(N, C, W, W)`` (or ``(C, W, W)`` of robot ``robot``)."""
        sim, know = self.sim, self.sim.knowledge
        out = self.ego.observe(sim.cells[None], know.local_z.reshape(1, self.n, -1),
                               know.occupancy.reshape(1, -1), know.local_known[None],
                               know.seen_cell[None], know.seen_health[None], padded=False)[0]
        return out if robot is None else out[robot]

    def _rebuild(self) -> None:
        """A new buffer, from scratch (a new episode, or a step the buffer did not follow);
        the views handed out before keep the old one."""
        sim = self.sim
        p = self.config.obs_radius
        if p:
            lx, ly = sim.shape
            self._buf = np.zeros((self.n, len(self.config.channels), lx + 2 * p, ly + 2 * p),
                                 dtype=np.float32)
            if "obstacles" in self._chan:
                self._buf[:, self._chan["obstacles"]] = 1.0        # the border: outside the grid
            self._buf[:, :, p:p + lx, p:p + ly] = self._full_maps()
        else:
            self._buf = self._full_maps()
        self._flat = self._buf.reshape(-1)
        self._all = self._buf.view()
        self._all.setflags(write=False)
        self._views = tuple(self._all)
        none = self._marked[0][:0]
        self._marked = (none, none)
        self._records = self._victim_records(sim.knowledge)
        self._mark(self._flat, sim)                    # the same marks: where they are
        self._obs_know, self._obs_step = sim.knowledge, sim.step_count

    def _victim_records(self, know) -> tuple | None:
        """What the victim and health marks are made of: ``(local_known, known flat, seen
        cells flat, seen health flat, offsets, victims, health)``: the offset per (robot,
        victim) entry of the first observed channel of the two, and the flat buffer from
        the place of each channel's offset on (None for a channel not observed); None
        without either channel."""
        if self._mark_offset is None:
            return None
        offsets = np.repeat(self._mark_offset, know.local_known.shape[1])
        targets = (None if shift is None else self._flat[shift:] for shift in self._mark_shifts)
        return (know.local_known, know.local_known.reshape(-1), know.seen_cell.reshape(-1),
                know.seen_health.reshape(-1), offsets, *targets)

    def _update(self) -> None:
        """The buffer after one step of the simulation: only what the step changed (the
        scanned cells, the obstacles first seen, the marks); a step it cannot follow
        leaves it to be rebuilt when observed."""
        sim = self.sim
        know = sim.knowledge
        if (self.reference or know is not self._obs_know or sim.step_count != self._obs_step + 1
                or know.last_scan is None
                or (self._records is not None and self._records[0] is not know.local_known)):
            self._obs_know = None                      # rebuilt when observed
            return
        flat = self._flat
        if self._loc is not None:
            own, _, after, _ = know.last_scan
            flat[self._loc[own]] = after.astype(np.float32)
        if self._obstacle_offset is not None and len(know.new_obstacles):
            new = know.new_obstacles if self._pad is None else self._pad[know.new_obstacles]
            flat[self._obstacle_offset + new] = 1.0
        self._mark(flat, sim)
        self._obs_step = sim.step_count

    def _mark(self, flat: np.ndarray, sim: Simulation) -> None:
        """The victim, health and robot marks of the last step cleared and set anew (flat
        indices: ``(N, V)`` entries of the known victims; ``(N, N)``, robot j's cell in robot
        i's observation)."""
        marked, marked_r = self._marked
        flat[marked_r] = 0.0
        records = self._records
        if records is not None:
            _, known, cells, health, offsets, victims, healths = records
            if victims is not None:
                victims[marked] = 0.0
            if healths is not None:
                healths[marked] = 0.0
            known = known.nonzero()[0]                                  # robot-major
            if self._pad is None:
                marked = (offsets + cells)[known]
            else:
                marked = offsets[known] + self._pad[cells[known]]
            if victims is not None:
                victims[marked] = 1.0
            if healths is not None:
                healths[marked] = (health[known] / 100.0).astype(np.float32)
        if self._robot_offset is not None:
            cells = sim.cells if self._pad is None else self._pad[sim.cells]
            marked_r = self._robot_offset + cells                       # (N, N)
            if len(set(sim.cell_list)) == self.n:                      # one write per entry
                flat[marked_r] = self._robot_marks
            else:
                flat[marked_r] = 0.5
                flat[marked_r.diagonal()] = 1.0                        # each robot's own cell
        self._marked = (marked, marked_r)

    def action_masks(self) -> np.ndarray:
        """``(N, 9)`` int8: 1 where a move of :data:`saropt.simulation.MOVES` is legal now
        (read-only; a new array every step)."""
        return self.sim.legal_moves().view(np.int8)

    def render(self) -> np.ndarray:
        """The current world as an RGB image (:func:`saropt.env.render.render_rgb`)."""
        return render_rgb(self.sim, self.config.render_cell_px)
