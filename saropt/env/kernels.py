"""Compiled kernels (numba) of one environment step: the same numbers as the numpy code.

Each kernel does in one call what :class:`saropt.simulation.Simulation` and
:class:`saropt.env.core.EnvCore` do in many numpy calls, on the same arrays, in place,
and bit for bit: the scan (eq. 1-4) on C and C_i with the robots' factors in robot
order, W learning the obstacles in the fields, the victims' walk (section 2.3) in
victim order from the numbers :class:`saropt.world.victims.VictimWalk` drew, the
victim maps V_i, and the egocentric windows of :class:`saropt.env.egocentric.EgoWindow`
(:mod:`saropt.env.batch_kernels` does the same for the ``B`` worlds of
:class:`saropt.env.batch.BatchWorld`).  The random numbers are never drawn here: the
callers pass what numpy's generators drew.

Importing this module imports numba (``pip install "saropt[fast]"``); saropt imports it
only when an environment asks for the kernels (``EnvConfig(kernels="numba")``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["health_block", "pairwise_sum", "perceive", "run_span", "scan", "scan_rows",
           "step_windows", "upper", "walk", "walk_draws", "windows"]


@njit(cache=True)
def _block_sum(a: np.ndarray, start: int, n: int) -> float:
    """numpy's pairwise sum of ``a[start:start + n]`` for ``n <= 128``: in order below 8,
    else 8 partial sums combined as a tree, then the rest in order."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[start + i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < n - (n % 8):
        at = start + i
        r0 += a[at]
        r1 += a[at + 1]
        r2 += a[at + 2]
        r3 += a[at + 3]
        r4 += a[at + 4]
        r5 += a[at + 5]
        r6 += a[at + 6]
        r7 += a[at + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return res


@njit(cache=True)
def pairwise_sum(a: np.ndarray, start: int, n: int) -> float:
    """The sum of ``a[start:start + n]`` in numpy's pairwise order (its ``add.reduce`` of a
    contiguous float64 array: blocks of at most 128 by :func:`_block_sum`, a longer part
    split at ``n // 2`` rounded down to a multiple of 8), without recursion (numba's
    cache does not keep recursive functions): a stack of parts to sum or to join."""
    if n <= 128:
        return _block_sum(a, start, n)
    todo = np.empty((128, 3), dtype=np.int64)       # (start, length, 1: join the last two)
    sums = np.empty(128)
    todo[0, 0], todo[0, 1], todo[0, 2] = start, n, 0
    top, done = 1, 0
    while top:
        top -= 1
        s, m, join = todo[top, 0], todo[top, 1], todo[top, 2]
        if join:
            done -= 1
            sums[done - 1] = sums[done - 1] + sums[done]
        elif m <= 128:
            sums[done] = _block_sum(a, s, m)
            done += 1
        else:
            half = m // 2
            half -= half % 8
            todo[top, 0], todo[top, 1], todo[top, 2] = s, m, 1
            todo[top + 1, 0], todo[top + 1, 1], todo[top + 1, 2] = s + half, m - half, 0
            todo[top + 2, 0], todo[top + 2, 1], todo[top + 2, 2] = s, half, 0
            top += 3
    return sums[0]


@njit(cache=True)
def scan(plan: np.ndarray, starts: np.ndarray, global_z: np.ndarray, local_z: np.ndarray,
         field: np.ndarray, old_field: np.ndarray, obstacles: np.ndarray,
         occupancy: np.ndarray, before: np.ndarray, after: np.ndarray, gain: np.ndarray,
         new_obstacles: np.ndarray) -> int:
    """One scan of every robot (eq. 1-4) from the robots' joined scan plans ``plan``
    ``(3, k)`` (rows: flat cells, robot-major cells of ``local_z``, sigma_i as float64
    bits; robot i's part ``starts[i]:starts[i + 1]``), in place on the flat maps
    ``global_z`` (the factors in plan order, as ``np.multiply.at``), ``local_z``,
    ``field`` (robot-major perception fields: ``old_field`` cleared, the new ones set)
    and ``occupancy`` (W learns every obstacle in the fields).  Fills ``before``,
    ``after`` (``local_z`` at the plan's cells), ``gain`` ``(N,)`` (C_i gained: the sum
    of ``before - after`` per robot, in numpy's order) and ``new_obstacles``; returns
    how many obstacles W learnt."""
    k = plan.shape[1]
    sigma = plan[2].view(np.float64)
    diff = np.empty(k)
    for t in range(k):
        c = plan[0, t]
        global_z[c] *= sigma[t]
        own = plan[1, t]
        b = local_z[own]
        a = b * sigma[t]
        local_z[own] = a
        before[t] = b
        after[t] = a
        diff[t] = b - a
    for t in range(old_field.shape[0]):
        field[old_field[t]] = False
    learnt = 0
    for t in range(k):
        field[plan[1, t]] = True
        c = plan[0, t]
        if obstacles[c] and not occupancy[c]:
            occupancy[c] = True
            new_obstacles[learnt] = c
            learnt += 1
    for i in range(starts.shape[0] - 1):
        n = starts[i + 1] - starts[i]
        # numpy's reduceat: the first element, then the pairwise sum of the rest
        gain[i] = diff[starts[i]] + pairwise_sum(diff, starts[i] + 1, n - 1) if n else 0.0
    return learnt


@njit(cache=True)
def walk(cells: np.ndarray, free: np.ndarray, options: np.ndarray, steps: np.ndarray,
         go: np.ndarray, q: np.ndarray, health: np.ndarray) -> None:
    """One step of the victims' walk in victim order, in place on ``cells`` (flat) and
    ``free`` (1: no obstacle and no victim): a living victim (``health`` not 0) whose
    draw ``go`` says move
    takes ``steps[q + pattern]`` from its cell, ``pattern`` the bits of its free
    neighbours (``options`` ``(S, 9)``, the neighbours and the cell; -1 blocked, which
    ``free[-1] = 0`` reads as taken), as :class:`saropt.world.victims.VictimWalk`."""
    for v in range(cells.shape[0]):
        if not (go[v] and health[v] != 0.0):
            continue
        old = cells[v]
        pattern = 0
        for j in range(8):
            if free[options[old, j]]:
                pattern |= 1 << j
        new = old + steps[q[v] + pattern]
        free[old] = 1
        free[new] = 0
        cells[v] = new


@njit(cache=True)
def perceive(step: int, robot_cells: np.ndarray, victim_cells: np.ndarray,
             health: np.ndarray, field: np.ndarray, size: int, seen_cell: np.ndarray,
             seen_health: np.ndarray, seen_step: np.ndarray, known: np.ndarray,
             visited: np.ndarray, pairs: np.ndarray) -> int:
    """V_i after a scan (:meth:`saropt.world.maps.Knowledge.perceive_cells`): the victims
    in robot i's field (``field`` robot-major, ``size`` cells a robot) are recorded in
    ``seen_*`` ``(N, V)`` and ``known = inside | visited``; ``pairs`` ``(N * V, 2)`` gets
    the (robot, victim) pairs that share a cell, robot-major; returns how many."""
    n, nv = seen_cell.shape
    m = 0
    for i in range(n):
        for v in range(nv):
            c = victim_cells[v]
            inside = field[i * size + c]
            if inside:
                seen_cell[i, v] = c
                seen_health[i, v] = health[v]
                seen_step[i, v] = step
            known[i, v] = inside or visited[i, v]
            if c == robot_cells[i]:
                pairs[m, 0] = i
                pairs[m, 1] = v
                m += 1
    return m


@njit(cache=True)
def windows(robot_cells: np.ndarray, local_z: np.ndarray, occupancy: np.ndarray,
            known: np.ndarray, seen_cell: np.ndarray, seen_health: np.ndarray,
            chan: np.ndarray, radius: int, lx: int, ly: int, out: np.ndarray) -> None:
    """The egocentric windows ``out`` ``(N, C, W, W)`` float32 (every entry written; its
    values on entry do not matter) of :meth:`saropt.env.egocentric.EgoWindow.observe`
    for one world: ``chan`` the channel index of uncertainty, victims, health, obstacles,
    robots (-1: not observed); ``local_z`` ``(N, S')``, ``occupancy`` ``(S',)`` flat
    (``S' >= Lx * Ly``).  Each robot's channels start at 0; then row by row of the
    window, the part inside the grid read from the maps, the rest (outside) an
    obstacle; then the marks."""
    n = robot_cells.shape[0]
    cu, cv, ch, co, cr = chan[0], chan[1], chan[2], chan[3], chan[4]
    width = 2 * radius + 1
    plane = width * width
    for i in range(n):
        flat = out[i].reshape(-1)               # (C * W * W,), the robot's channels
        flat[:] = 0.0
        x0 = robot_cells[i] // ly - radius
        y0 = robot_cells[i] % ly - radius
        lo = max(0, -y0)                        # the window's columns inside the grid
        hi = min(width, ly - y0)
        for a in range(width):
            x = x0 + a
            if x < 0 or x >= lx:
                if co >= 0:
                    start = co * plane + a * width
                    flat[start:start + width] = 1.0
                continue
            at = x * ly + y0
            if cu >= 0:
                start = cu * plane + a * width
                for b in range(lo, hi):
                    flat[start + b] = local_z[i, at + b]
            if co >= 0:
                start = co * plane + a * width
                for b in range(lo):
                    flat[start + b] = 1.0
                for b in range(lo, hi):
                    if occupancy[at + b]:
                        flat[start + b] = 1.0
                for b in range(hi, width):
                    flat[start + b] = 1.0
        if cv >= 0 or ch >= 0:
            for v in range(known.shape[1]):
                if not known[i, v]:
                    continue
                a = seen_cell[i, v] // ly - x0
                b = seen_cell[i, v] % ly - y0
                if 0 <= a <= 2 * radius and 0 <= b <= 2 * radius:
                    if cv >= 0:
                        out[i, cv, a, b] = 1.0
                    if ch >= 0:
                        out[i, ch, a, b] = np.float32(seen_health[i, v] / 100.0)
        if cr >= 0:
            for j in range(n):
                a = robot_cells[j] // ly - x0
                b = robot_cells[j] % ly - y0
                if 0 <= a <= 2 * radius and 0 <= b <= 2 * radius:
                    out[i, cr, a, b] = 0.5
            out[i, cr, radius, radius] = 1.0


@njit(inline="always")
def run_span(rows: np.ndarray, g: int, x: int, y: int, lx: int, ly: int
             ) -> tuple[int, int, int, int]:
    """Run ``g`` of ``rows`` (:func:`scan_rows`) from the cell ``(x, y)``, clipped to the
    grid: ``(at, t0, lo, hi)``, its cells ``at + j`` with sigma ``sigmas[t0 + j]`` for ``j``
    in ``lo:hi`` (empty when the run lies off the grid)."""
    fx = x + rows[0, g]
    if fx < 0 or fx >= lx:
        return 0, 0, 0, 0
    y0 = y + rows[1, g]
    return fx * ly + y0, rows[3, g], max(0, -y0), min(rows[2, g], ly - y0)


@njit(cache=True)
def scan_rows(cells: np.ndarray, rows: np.ndarray, sigmas: np.ndarray, starts: np.ndarray,
              lx: int, ly: int, global_z: np.ndarray, local_z: np.ndarray, field: np.ndarray,
              obstacles: np.ndarray, occupancy: np.ndarray, own: np.ndarray, old: int,
              gain: np.ndarray) -> int:
    """:func:`scan` from the robots' ``cells`` and their stencils (in the order of
    :class:`saropt.world.sensor.ScanPlans`, clipped to the grid) as runs of cells along y: ``rows`` ``(4, R)`` the runs
    (dx, the first dy, the length, the index of the run's first cell in ``sigmas``),
    robot i's runs ``starts[i]:starts[i + 1]``; a run is clipped to the grid once instead
    of testing every cell.  The last fields (the first ``old`` cells of ``own``) are
    cleared from ``field``, then ``own`` gets the new fields' robot-major cells; returns
    their number."""
    size = lx * ly
    for t in range(old):
        field[own[t]] = False
    k = 0
    diff = np.empty(own.shape[0])
    for i in range(cells.shape[0]):
        x, y = cells[i] // ly, cells[i] % ly
        first = k
        shift = i * size
        for g in range(starts[i], starts[i + 1]):
            at, t0, lo, hi = run_span(rows, g, x, y, lx, ly)
            for j in range(lo, hi):
                c = at + j
                s = sigmas[t0 + j]
                global_z[c] *= s
                o = shift + c
                b = local_z[o]
                a = b * s
                local_z[o] = a
                diff[k] = b - a
                own[k] = o
                field[o] = True
                if obstacles[c] and not occupancy[c]:
                    occupancy[c] = True
                k += 1
        n = k - first
        gain[i] = diff[first] + pairwise_sum(diff, first + 1, n - 1) if n else 0.0
    return k


#: The places in the header of :func:`step_windows`'s ``pack`` (an int64 array): where
#: each table starts in it, then the grid's and the episode's sizes.
TABLES, OBSTACLES, OPTIONS, STEPS, ROWS, SIGMAS, STARTS, CHAN, OWN, PAIRS, END = range(11)
LX, LY, RADIUS, OLD, HEADER = 11, 12, 13, 14, 16


@njit(cache=True)
def step_windows(pack: np.ndarray, moves: np.ndarray, cells: np.ndarray, global_z: np.ndarray,
                 local_z: np.ndarray, field: np.ndarray, occupancy: np.ndarray,
                 victims: np.ndarray, free: np.ndarray, go: np.ndarray, q: np.ndarray,
                 walk_row: int,
                 hrows: np.ndarray, health_row: int, frozen: np.ndarray, found: bool,
                 seen_cell: np.ndarray, seen_health: np.ndarray, seen_step: np.ndarray,
                 known: np.ndarray, visited: np.ndarray, step: int, new: np.ndarray,
                 illegal: np.ndarray, gain: np.ndarray, out: np.ndarray) -> int:
    """One whole step of a world with egocentric observations, in place: the moves,
    :func:`scan_rows`, :func:`walk`, the health, :func:`perceive` and :func:`windows`.

    ``pack`` (int64) holds what stays fixed through an episode, each part from the place
    its header entry (:data:`TABLES` ...) gives: the move tables ``(2, S * 9)`` (the next
    cell and 1 if the move is illegal, by ``9 * cell + move``), the obstacles ``(S,)``,
    the walk's options ``(S, 9)`` and steps, the stencils' runs ``(4, R)`` and their
    starts ``(N + 1,)`` (:func:`scan_rows`), sigma_i ``(K,)`` (float64 bits), the
    channels ``(5,)``, the fields'
    robot-major cells ``own`` ``(K,)`` (the first ``pack[OLD]`` the last fields; rewritten)
    and the pairs ``(N * V, 2)`` (filled); ``LX``, ``LY``, ``RADIUS`` the sizes.  The flat
    maps ``global_z``, ``local_z``, ``field``, ``occupancy`` change in place, as the
    walk's ``victims`` and ``free``; ``go`` and ``q`` ``(block, V)`` the walk's draws
    (whether the victim tries to move, and its ``q``) of which row ``walk_row`` is this
    step's;
    ``hrows`` ``(block + 1, V)`` the health, row ``health_row`` now and the next row the
    step's (the ``frozen`` keep theirs if ``found``, written into it); the victim records
    ``seen_*``, ``known``, ``visited`` ``(N, V)``.  Fills ``new`` ``(N,)`` the robots' new
    cells, ``illegal`` ``(N,)``, ``gain`` ``(N,)`` and ``out`` ``(N, C, W, W)`` float32
    the windows (every entry written); returns the number of pairs (robot-major in ``pack``)."""
    n = cells.shape[0]
    lx, ly = pack[LX], pack[LY]
    size = lx * ly
    tables = pack[pack[TABLES]:pack[TABLES] + 18 * size]
    for i in range(n):
        at = 9 * cells[i] + moves[i]
        new[i] = tables[at]
        illegal[i] = tables[9 * size + at] != 0
    r = pack[SIGMAS] - pack[ROWS]
    rows = pack[pack[ROWS]:pack[SIGMAS]].reshape((4, r // 4))
    sigmas = pack[pack[SIGMAS]:pack[STARTS]].view(np.float64)
    starts = pack[pack[STARTS]:pack[CHAN]]
    own = pack[pack[OWN]:pack[PAIRS]]
    obstacles = pack[pack[OBSTACLES]:pack[OPTIONS]]
    length = scan_rows(new, rows, sigmas, starts, lx, ly, global_z, local_z, field,
                       obstacles, occupancy, own, pack[OLD], gain)
    pack[OLD] = length
    nv = victims.shape[0]
    now, stepped = hrows[health_row], hrows[health_row + 1]
    if nv:
        options = pack[pack[OPTIONS]:pack[STEPS]].reshape((size, 9))
        steps = pack[pack[STEPS]:pack[ROWS]]
        walk(victims, free, options, steps, go[walk_row], q[walk_row], now)
        if found:
            for v in range(nv):
                if frozen[v]:
                    stepped[v] = now[v]
    pairs = pack[pack[PAIRS]:pack[PAIRS] + 2 * n * nv].reshape((n * nv, 2))
    m = perceive(step, new, victims, stepped, field, size, seen_cell, seen_health,
                 seen_step, known, visited, pairs)
    windows(new, local_z.reshape((n, size)), occupancy, known, seen_cell, seen_health,
            pack[pack[CHAN]:pack[OWN]], pack[RADIUS], lx, ly, out)
    return m


@njit(cache=True)
def upper(thresholds: np.ndarray, x: float) -> int:
    """``np.searchsorted(thresholds, x, side="right")`` (how many of the sorted
    ``thresholds`` are ``<= x``), without branches on the data: a random draw makes a
    search's branches unpredictable."""
    n = thresholds.shape[0]
    if n == 0:
        return 0
    base = 0
    while n > 1:
        half = n // 2
        base += half * (thresholds[base + half] <= x)
        n -= half
    return base + (thresholds[base] <= x)


@njit(cache=True)
def walk_draws(draws: np.ndarray, stay: float, thresholds: np.ndarray, go: np.ndarray,
               q: np.ndarray) -> None:
    """What :meth:`saropt.world.victims.VictimWalk.step` makes of a block of draws
    ``(block, V, 2)``: ``go`` ``(block, V)`` the first draw ``>= stay`` (the victim tries to
    move) and ``q`` the interval of the second among the ``thresholds`` (numpy's
    ``searchsorted(..., "right")``) times 256."""
    for t in range(draws.shape[0]):
        for v in range(draws.shape[1]):
            go[t, v] = draws[t, v, 0] >= stay
            q[t, v] = upper(thresholds, draws[t, v, 1]) * 256


@njit(cache=True)
def health_block(start: np.ndarray, model: np.ndarray, rows: np.ndarray) -> None:
    """The rows of :class:`saropt.world.victims.HealthTrajectory`'s next block: ``rows``
    ``(block, V)`` the health after 1, 2, ... steps of eq. 5-6 from ``start`` ``(V,)``,
    without the freeze (the IEEE operations of :func:`saropt.world.victims.health_step`;
    ``model`` = alpha, beta, gamma, critical)."""
    alpha, beta, gamma, critical = model[0], model[1], model[2], model[3]
    for v in range(start.shape[0]):
        h = start[v]
        for t in range(rows.shape[0]):
            dh = -alpha if h >= critical else h * beta - gamma
            dh = dh + h
            h = dh if dh >= 0.0 else 0.0
            rows[t, v] = h
