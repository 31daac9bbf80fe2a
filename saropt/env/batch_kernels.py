"""Compiled kernels (numba) of the vector environments: one call steps all ``B`` worlds.

:func:`batch_step` does, world after world, what :meth:`saropt.env.batch.BatchWorld.step_all`
does with numpy on the whole batch, bit for bit: the moves, the scans (eq. 1-4) on C and
C_i with the robots' factors in robot order, W learning the obstacles in the fields, the
victims' walk (section 2.3) in victim order, the health (eq. 5-6), V_i and the
detections; then the rewards, the ends of the episodes and, with the egocentric window,
each world's windows while its maps are in the cache.  :func:`batch_windows` cuts the
windows alone (after a reset).  The random numbers are never drawn here: the walk's
blocks come from each world's numpy generator (:func:`walk_codes` turns a block into
what the walk reads).

Cells are flat (``x * Ly + y``); ``xs``, ``ys`` the tables of a flat cell's ``x`` and
``y`` (a table costs less than a division).  Importing this module imports numba.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from saropt.env.kernels import pairwise_sum, run_span

__all__ = ["batch_step", "batch_windows", "code_table", "walk_codes", "window_world"]

_U = np.uint64          # an index that numba need not test for a negative value


def code_table(thresholds: np.ndarray, bins: int = 1024) -> np.ndarray:
    """``(bins + 1,)`` int64: entry ``k`` how many ``thresholds`` lie at or below
    ``(k - 1) / bins`` (0 for ``k = 0``), a count that a draw ``w`` with ``int(w * bins) = k``
    never falls short of (``w * bins`` may round up to the next integer), for
    :func:`walk_codes`."""
    edges = (np.arange(bins + 1) - 1) / bins
    table = np.searchsorted(thresholds, edges, side="right")
    table[0] = 0
    return table.astype(np.int64)


@njit(cache=True, error_model="numpy")
def walk_codes(draws: np.ndarray, stay: float, thresholds: np.ndarray, table: np.ndarray,
               codes: np.ndarray, worlds: np.ndarray) -> None:
    """What the walk reads of the blocks of draws ``(B, block, V, 2)`` of the ``worlds``:
    ``codes`` ``(B, block, V)`` -1 where the first draw is below ``stay`` (the victim does
    not try to move), else the interval of the second among the sorted ``thresholds``
    (how many lie at or below it: numpy's ``searchsorted(..., "right")``) times 256, as
    :class:`saropt.world.victims.VictimWalk`; the count starts from ``table``
    (:func:`code_table`) and steps over the thresholds up to the draw."""
    bins = table.shape[0] - 1
    nt = thresholds.shape[0]
    m = _U(draws.shape[1] * draws.shape[2])
    for w in worlds:
        d = draws[w].reshape(-1)
        c = codes[w].reshape(-1)
        for k in range(_U(0), m):
            if d[_U(2) * k] >= stay:
                u = d[_U(2) * k + _U(1)]
                j = table[_U(u * bins)]
                while j < nt and thresholds[_U(j)] <= u:
                    j += 1
                c[k] = j * 256
            else:
                c[k] = -1


@njit(cache=True, error_model="numpy", inline="always")
def _scan_world(cells: np.ndarray, xs: np.ndarray, ys: np.ndarray, runs: np.ndarray,
                starts: np.ndarray, sigmas: np.ndarray, lx: int, ly: int, global_z: np.ndarray,
                local_z: np.ndarray, obstacles: np.ndarray, occupancy: np.ndarray,
                track_global: bool, gain: np.ndarray, diff: np.ndarray) -> None:
    """Every robot's scan in one world (``local_z`` ``(N, S + 1)``, the other maps
    ``(S + 1,)``) from the stencils' runs along y (:func:`saropt.env.kernels.scan_rows`):
    the cells of the field tables in their order; ``gain`` ``(N,)`` summed in numpy's
    order (``np.add.reduceat``), ``diff`` ``(K,)`` scratch.  The cells are indexed
    unsigned (no test for a negative index)."""
    for i in range(cells.shape[0]):
        x, y = xs[cells[i]], ys[cells[i]]
        own = local_z[i]
        m = _U(0)
        for g in range(starts[i], starts[i + 1]):
            at, t0, lo, hi = run_span(runs, g, x, y, lx, ly)
            for j in range(lo, hi):
                c = _U(at + j)
                s = sigmas[_U(t0 + j)]
                if track_global:
                    global_z[c] *= s
                b = own[c]
                a = b * s
                own[c] = a
                occupancy[c] |= obstacles[c]        # without a branch: W learns an obstacle
                diff[m] = b - a
                m += _U(1)
        gain[i] = diff[0] + pairwise_sum(diff, 1, np.int64(m) - 1)


@njit(cache=True, error_model="numpy", inline="always")
def _walk_world(victims: np.ndarray, free: np.ndarray, options: np.ndarray, steps: np.ndarray,
                codes: np.ndarray, health: np.ndarray) -> None:
    """One step of a world's victims' walk in victim order, in place on ``victims`` and
    ``free`` (1: no obstacle and no victim; the sentinel 0): a living victim whose
    ``codes`` entry is not -1 takes ``steps[code + pattern]``, ``pattern`` the bits of
    its free neighbours (``options`` ``(S + 1, 8)``, the sentinel where blocked; read
    flat and unsigned)."""
    near = options.reshape(-1)
    for v in range(victims.shape[0]):
        code = codes[v]
        if code < 0 or health[v] == 0.0:
            continue
        old = victims[v]
        at = _U(old * 8)
        pattern = 0
        for j in range(8):
            pattern |= np.int64(free[_U(near[at + _U(j)])]) << j
        new = old + steps[_U(code + pattern)]
        free[_U(old)] = 1
        free[_U(new)] = 0
        victims[v] = new


@njit(cache=True, error_model="numpy", inline="always")
def _victims_world(w: int, cells: np.ndarray, xs: np.ndarray, ys: np.ndarray,
                   victims: np.ndarray, health: np.ndarray, model: np.ndarray,
                   masks: np.ndarray, records: tuple, found: np.ndarray, frozen: np.ndarray,
                   freeze: bool, bonus: np.ndarray, step: int, here: np.ndarray) -> None:
    """Eq. 5-6 on world ``w``'s victims in place (:func:`saropt.world.victims.health_step`,
    its IEEE operations in its order; ``model`` = alpha, beta, gamma, critical; the
    ``frozen`` keep theirs), then V and V_i (:meth:`saropt.env.batch.BatchWorld._perceive`):
    a victim is in robot i's field when its offset ``(dx, dy)`` from the robot is one of
    robot i's stencil (``masks`` ``(N, 2H + 1, 2H + 1)``); ``records`` = (seen_cell,
    seen_health, seen_step, known, visited) ``(B, N, V)``; ``found``, ``frozen`` ``(B, V)``;
    ``bonus`` ``(B, N)`` (zeros on entry): the victims found alive for the first time at
    the robot's cell; ``here`` ``(2, N)`` scratch (the robots' x and y)."""
    alpha, beta, gamma, critical = model[0], model[1], model[2], model[3]
    nv = health.shape[1]
    for v in range(nv):
        if not frozen[w, v]:
            h = health[w, v]
            dh = -alpha if h >= critical else h * beta - gamma
            dh = dh + h
            health[w, v] = dh if dh >= 0.0 else 0.0
    seen_cell, seen_health, seen_step, known, visited = records
    n = cells.shape[1]
    width = masks.shape[1]
    half = width // 2
    flat = masks.reshape(-1)
    for i in range(n):
        here[0, i] = xs[cells[w, i]] - half
        here[1, i] = ys[cells[w, i]] - half
    for v in range(nv):
        c = victims[w, v]
        vx, vy = xs[c], ys[c]
        newly = False
        for i in range(n):
            dx = vx - here[0, i]
            dy = vy - here[1, i]
            if dx == half and dy == half:
                visited[w, i, v] = True
                newly = newly or not found[w, v]
            seen = (0 <= dx < width and 0 <= dy < width
                    and flat[_U((i * width + dx) * width + dy)])
            if seen:
                seen_cell[w, i, v] = c
                seen_health[w, i, v] = health[w, v]
                seen_step[w, i, v] = step
            known[w, i, v] = seen or visited[w, i, v]
        if newly:
            found[w, v] = True
            if freeze:
                frozen[w, v] = True
            if health[w, v] > 0:
                for i in range(n):
                    if cells[w, i] == c:
                        bonus[w, i] += 1


@njit(cache=True, error_model="numpy", inline="always")
def window_world(cells: np.ndarray, xs: np.ndarray, ys: np.ndarray, local_z: np.ndarray,
                 occupancy: np.ndarray, known: np.ndarray, seen_cell: np.ndarray,
                 seen_health: np.ndarray, chan: np.ndarray, lx: int, ly: int,
                 out: np.ndarray) -> None:
    """One world's egocentric windows ``out`` ``(N, C, W, W)`` float32 (its values on
    entry do not matter) of :meth:`saropt.env.egocentric.EgoWindow.observe`:
    ``chan`` the channel index of uncertainty, victims, health, obstacles, robots (-1:
    not observed); ``local_z`` ``(N, S + 1)``, ``occupancy`` ``(S + 1,)``.  Zeros first
    (but the obstacles, every entry of which is written); then the cells of the window
    inside the grid read the maps and those outside are obstacles; then the marks.  The
    rows are written through unsigned flat indices (no test for a negative index; a row
    starting left of the grid wraps around and back, modulo 2**64)."""
    n = cells.shape[0]
    cu, cv, ch, co, cr = chan[0], chan[1], chan[2], chan[3], chan[4]
    width = out.shape[3]
    radius = width // 2
    plane = width * width
    flat = out.reshape(-1)
    lz = local_z.reshape(-1)
    s1 = local_z.shape[1]
    nc = out.shape[1]
    for i in range(n):
        base = i * nc * plane
        for c in range(nc):                     # zeros, but the obstacles (all written)
            if c != co:
                at = _U(base + c * plane)
                for k in range(_U(0), _U(plane)):
                    flat[at + k] = 0.0
        x0 = xs[cells[i]] - radius
        y0 = ys[cells[i]] - radius
        lo = _U(max(0, -y0))                    # the window's columns inside the grid
        hi = _U(min(width, ly - y0))
        a0 = max(0, -x0)                        # and its rows
        a1 = min(width, lx - x0)
        if co >= 0:                             # the rows outside: obstacles
            row = _U(base + co * plane)
            for k in range(_U(0), _U(a0 * width)):
                flat[row + k] = 1.0
            for k in range(_U(a1 * width), _U(plane)):
                flat[row + k] = 1.0
        for a in range(a0, a1):
            at = _U((x0 + a) * ly + y0)
            if cu >= 0:
                row = _U(base + cu * plane + a * width)
                own = _U(i * s1) + at
                for b in range(lo, hi):
                    flat[row + b] = lz[own + b]
            if co >= 0:
                row = _U(base + co * plane + a * width)
                for b in range(_U(0), lo):
                    flat[row + b] = 1.0
                for b in range(lo, hi):
                    flat[row + b] = np.float32(occupancy[at + b])
                for b in range(hi, _U(width)):
                    flat[row + b] = 1.0
        if cv >= 0 or ch >= 0:
            for v in range(known.shape[1]):
                if not known[i, v]:
                    continue
                a = xs[seen_cell[i, v]] - x0
                b = ys[seen_cell[i, v]] - y0
                if 0 <= a < width and 0 <= b < width:
                    at = base + a * width + b
                    if cv >= 0:
                        flat[at + cv * plane] = 1.0
                    if ch >= 0:
                        flat[at + ch * plane] = np.float32(seen_health[i, v] / 100.0)
        if cr >= 0:
            at = base + cr * plane
            for j in range(n):
                a = xs[cells[j]] - x0
                b = ys[cells[j]] - y0
                if 0 <= a < width and 0 <= b < width:
                    flat[at + a * width + b] = 0.5
            flat[at + radius * width + radius] = 1.0


@njit(cache=True, error_model="numpy", inline="always")
def _own_rewards(gain: np.ndarray, bonus: np.ndarray, illegal: np.ndarray, weight: float,
                 victim_bonus: float, penalty: float, rewards: np.ndarray) -> None:
    """``rewards`` ``(B, N)`` of the own scope by the operations of
    :class:`saropt.env.vector_core.VectorCore` in their order: the weighted gain, plus the
    bonus term in every world if any world has a bonus, minus the penalty term."""
    with_bonus = victim_bonus != 0.0 and bonus.any()
    for w in range(gain.shape[0]):
        for i in range(gain.shape[1]):
            r = gain[w, i] if weight == 1.0 else weight * gain[w, i]
            if with_bonus:
                r = r + victim_bonus * bonus[w, i]
            if penalty != 0.0:
                r = r - penalty * illegal[w, i]
            rewards[w, i] = r


@njit(cache=True, error_model="numpy")
def batch_step(moves: np.ndarray, cells: np.ndarray, geo: np.ndarray, maps: tuple,
               stencils: tuple, track_global: bool, walkers: tuple, health: np.ndarray,
               model: np.ndarray, frozen: np.ndarray, freeze: bool, records: tuple,
               found: np.ndarray, step: np.ndarray, lookup: tuple, ends: tuple,
               outputs: tuple, chan: np.ndarray, out: np.ndarray, masks: np.ndarray) -> int:
    """:meth:`saropt.env.batch.BatchWorld.step_all` of every world, world after world, in
    place on the worlds' arrays (``cells`` ``(B, N)``, ``health`` ``(B, V)``, ``step``
    ``(B,)`` and the rest): ``maps`` = (obstacles, global_z, local_z, occupancy)
    ``(B, [N,] S + 1)``; ``stencils`` = (runs, their starts, sigmas) of
    :func:`_scan_world`; ``walkers`` = (victim cells ``(B, V)``, free ``(B, S + 1)``,
    options ``(S + 1, 8)``, steps, codes ``(B, block, V)`` (:func:`walk_codes`), the
    row of this step in world b's block ``(B,)``, moved on by one); ``records`` =
    (seen_cell, seen_health, seen_step, known, visited) ``(B, N, V)``; ``lookup`` =
    (xs, ys, the stencils' masks, Lx, Ly).

    ``ends`` = (certainty weight, victim bonus, illegal-move penalty, own scope,
    terminate when all found, max steps): with the own scope the rewards of
    :class:`saropt.env.config.RewardConfig` as :class:`saropt.env.vector_core.VectorCore`
    computes them (else left to the caller).  ``outputs`` = (illegal, gain, bonus
    (zeros on entry), rewards ``(B, N)``, terminated, truncated, ended ``(B,)``) are
    filled.  With ``out`` ``(B, N, C, W, W)`` float32 (an empty first axis: none) also
    each world's windows (:func:`window_world`, ``chan`` the channels), with ``masks``
    ``(B, N, 9)`` int8 (an empty first axis: none) the legal moves from the new cells
    (:meth:`saropt.env.batch.BatchWorld.legal_moves`).  Returns how many episodes ended."""
    b, n = cells.shape
    obstacles, global_z, local_z, occupancy = maps
    victims, free, options, steps, codes, rows = walkers
    seen_cell, seen_health, seen_step, known, visited = records
    xs, ys, fields, lx, ly = lookup
    weight, victim_bonus, penalty, own_scope, when_found, max_steps = ends
    illegal, gain, bonus, rewards, terminated, truncated, ended = outputs
    runs, starts, sigmas = stencils
    nv = health.shape[1]
    diff = np.empty(sigmas.shape[0])
    here = np.empty((2, n), dtype=np.int64)
    cut = out.shape[0] == b
    legal = masks.shape[0] == b
    count = 0
    for w in range(b):
        step[w] += 1
        for i in range(n):
            nxt = geo[cells[w, i], moves[w, i]]
            bad = obstacles[w, nxt]
            illegal[w, i] = bad
            if not bad:
                cells[w, i] = nxt
        _scan_world(cells[w], xs, ys, runs, starts, sigmas, lx, ly, global_z[w], local_z[w],
                    obstacles[w], occupancy[w], track_global, gain[w], diff)
        all_found = False
        if nv:
            row = rows[w]
            rows[w] = row + 1
            _walk_world(victims[w], free[w], options, steps, codes[w, row], health[w])
            _victims_world(w, cells, xs, ys, victims, health, model, fields, records, found,
                           frozen, freeze, bonus, step[w], here)
            if when_found:
                all_found = True
                for v in range(nv):
                    if not found[w, v]:
                        all_found = False
                        break
        terminated[w] = all_found
        truncated[w] = step[w] >= max_steps and not all_found
        ended[w] = terminated[w] or truncated[w]
        count += ended[w]
        if cut:
            window_world(cells[w], xs, ys, local_z[w], occupancy[w], known[w], seen_cell[w],
                         seen_health[w], chan, lx, ly, out[w])
        if legal:
            for i in range(n):
                for k in range(9):
                    masks[w, i, k] = 0 if obstacles[w, geo[cells[w, i], k]] else 1
    if own_scope:
        _own_rewards(gain, bonus, illegal, weight, victim_bonus, penalty, rewards)
    return count


@njit(cache=True, error_model="numpy")
def batch_windows(cells: np.ndarray, xs: np.ndarray, ys: np.ndarray, local_z: np.ndarray,
                  occupancy: np.ndarray, known: np.ndarray, seen_cell: np.ndarray,
                  seen_health: np.ndarray, chan: np.ndarray, lx: int, ly: int,
                  worlds: np.ndarray, out: np.ndarray) -> None:
    """:func:`window_world` of the ``worlds`` into ``out`` ``(B, N, C, W, W)`` float32."""
    for w in worlds:
        window_world(cells[w], xs, ys, local_z[w], occupancy[w], known[w], seen_cell[w],
                     seen_health[w], chan, lx, ly, out[w])
