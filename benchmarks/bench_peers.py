"""saropt's environments beside POGEMA and DSSE, in one process: env steps/s and agent-steps/s.

    OMP_NUM_THREADS=1 python benchmarks/bench_peers.py [--steps 5000] [--repeat 3] [--quick]

Every environment gets pre-drawn random actions; resets are not timed; each case reports
the best of ``--repeat`` rounds of ``--steps`` steps, in CPU time of this process
(``time.process_time``: the time spent waiting for a core on a shared machine does not
count), the rounds of a case's environments interleaved (so that a change of the
machine's load hits all of them alike).  The cases:

1. 2 agents, about 32 x 32, observation radius 5: saropt's ``SarParallelEnv`` with the
   egocentric window ``EnvConfig(obs_radius=5)`` on ``scenarios/peers_32x32.yaml`` (and,
   for reference, the same with full-map observations), POGEMA 32 x 32 with 2 agents
   and ``obs_radius=5``, DSSE on a 32 x 32 grid with 2 drones;
2. 10 agents: saropt 100 x 100 with 10 robots (``scenarios/ten_robots_100x100_env.yaml``,
   window radius 5), POGEMA 64 x 64 with 10 agents, DSSE 40 x 40 with 10 drones;
3. the vector environments with B = 64 worlds of case 1 (``SarBatchedParallelEnv.step_arrays``
   and the Gymnasium ``SarVectorEnv``, and the batched env with B / 8 worlds, with and
   without the kernels, from which the time of a batched step is split into a fixed part and a part per world: in that
   model the ratio to the single env approaches single step / per world as B grows)
   against the single environment of case 1, and B = 64
   worlds of case 2 against its single environment, each single environment measured
   again with its rounds interleaved with the vector envs' (so that both see the same
   load); a vector round is ``--vector-steps`` batched steps (a quarter of them for case
   2) after an untimed reset (no world's episode ends within it, so no autoreset is
   timed).

4. the cost of one step of the single environment of case 1, layer by layer, in
   microseconds: the simulator's step alone (``Simulation.step_moves``: moves, scans
   eq. 1-4, the victims' walk and health eq. 5-6, detection and victim maps), then with
   the rewards and the observation buffer's update (``EnvCore.step``), then with the
   windows cut out, then the whole PettingZoo ``step`` (dicts, infos), with the kernels
   also without the PettingZoo dicts (``EnvCore.step_windows``: the compiled step, the
   rewards, the episode's end), beside POGEMA's
   whole step (rounds interleaved).

With numba installed (``pip install -e '.[fast]'``) cases 1-3 also run saropt's single
environment with ``EnvConfig(kernels="numba")`` (rows marked numba; case 3 also the
vector envs with it, against the single env with it), and the targets are printed for
them as well.

The peers are optional (``pip install -e '.[bench]'``); a missing one is reported as
missing and its rows are left out.  POGEMA 1.4 pins ``pydantic<=1.9`` and Gymnasium 0.28:
install it beside saropt with ``pip install --no-deps pogema==1.4.0``; this benchmark
imports it against ``pydantic.v1`` (part of pydantic 2) and runs its environment class
``pogema.envs.Pogema`` without the gym wrappers of ``pogema_v0`` (time limit and metrics,
which need attribute forwarding that Gymnasium >= 1.0 removed), resetting every
256 steps itself -- so POGEMA's numbers here are, if anything, flattering.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import io
import sys
import time
from pathlib import Path

import numpy as np

from saropt.env import EnvConfig, SarBatchedParallelEnv, SarParallelEnv, SarVectorEnv
from saropt.world.scenario import load_scenario

HERE = Path(__file__).parent
PEERS = HERE / "scenarios" / "peers_32x32.yaml"
TEN = HERE / "scenarios" / "ten_robots_100x100_env.yaml"


# ------------------------------------------------------------------ timing
def best_rate(make_round, repeat: int) -> float:
    """The best steps per CPU second over ``repeat`` rounds; ``make_round()`` returns
    ``(steps, cpu seconds)`` of one round (resets excluded by the round itself)."""
    return best_rates([make_round], repeat)[0]


def best_rates(make_rounds, repeat: int) -> list[float]:
    """:func:`best_rate` of several environments, their rounds interleaved (so that a
    change of the machine's load hits all of them alike)."""
    best = [0.0] * len(make_rounds)
    for _ in range(repeat):
        for k, make_round in enumerate(make_rounds):
            steps, seconds = make_round()
            best[k] = max(best[k], steps / seconds)
    return best


def _timed_loop(step, actions, done, reset) -> tuple[int, float]:
    """Steps ``actions`` through ``step``; ``done(result)`` -> call ``reset`` (untimed)."""
    spent = 0.0
    t0 = time.process_time()
    for a in actions:
        result = step(a)
        if done(result):
            spent += time.process_time() - t0
            reset()
            t0 = time.process_time()
    return len(actions), spent + time.process_time() - t0


# ------------------------------------------------------------------ saropt
def single_rounds(scenario, config: EnvConfig, steps: int):
    """A round maker of the single env (see :func:`best_rate`)."""
    env = SarParallelEnv(scenario, config)
    env.reset(seed=0)
    agents = env.possible_agents
    env.step(dict.fromkeys(agents, 0))                 # untimed: compiles the kernels, if any
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def one_round():
        moves = rng.integers(0, 9, (steps, len(agents))).tolist()
        actions = [dict(zip(agents, m)) for m in moves]
        return _timed_loop(env.step, actions, lambda r: not env.agents, env.reset)

    return one_round


def vector_rounds(scenario, config: EnvConfig, n_worlds: int, steps: int, gym_api: bool):
    """A round maker of the batched env (``gym_api``: the Gymnasium VectorEnv), in world-steps."""
    env = (SarVectorEnv if gym_api else SarBatchedParallelEnv)(scenario, n_worlds, config)
    n = env.core.n
    steps = min(steps, env.core.max_steps - 1)
    rng = np.random.default_rng(0)
    step = env.step if gym_api else env.step_arrays
    env.reset(seed=0)
    step(np.zeros(n_worlds * n if gym_api else (n_worlds, n), dtype=np.int64))   # untimed: compiles
    seed = [0]

    def one_round():
        moves = rng.integers(0, 9, (steps, n_worlds * n) if gym_api else (steps, n_worlds, n))
        env.reset(seed=seed[0])
        seed[0] += n_worlds
        t0 = time.process_time()
        for m in moves:
            step(m)
        return steps * n_worlds, time.process_time() - t0

    return one_round


# ------------------------------------------------------------------ peers
def import_pogema():
    """``(pogema module, Pogema class, GridConfig)`` or a string saying why not."""
    def load():
        mod = importlib.import_module("pogema")
        from pogema.envs import Pogema
        return mod, Pogema, mod.GridConfig

    try:
        return load()
    except ImportError as e:
        if "pogema" in str(e):
            return f"missing ({e}); pip install --no-deps pogema==1.4.0"
        reason = e
    except Exception as e:          # pydantic 2 against POGEMA's pydantic 1 models
        reason = e
    for name in [m for m in sys.modules if m == "pogema" or m.startswith("pogema.")]:
        del sys.modules[name]
    import pydantic
    import pydantic.v1
    sys.modules["pydantic"] = pydantic.v1
    try:
        return load()
    except Exception as e:
        return f"not importable ({reason!r}; with pydantic.v1: {e!r})"
    finally:
        sys.modules["pydantic"] = pydantic


def pogema_rounds(pg, agents: int, size: int, steps: int):
    """A round maker of POGEMA ``size x size`` with ``agents`` agents, radius 5 (see :func:`best_rate`)."""
    _, Pogema, GridConfig = pg
    env = Pogema(grid_config=GridConfig(num_agents=agents, size=size, obs_radius=5, density=0.3,
                                        seed=0, max_episode_steps=256))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    count = [0]
    seed = [0]

    def done(result) -> bool:
        count[0] += 1
        return count[0] % 256 == 0 or all(result[2]) or all(result[3])

    def reset():
        seed[0] += 1
        env.reset(seed=seed[0])

    def one_round():
        actions = rng.integers(0, 5, (steps, agents)).tolist()
        return _timed_loop(env.step, actions, done, reset)

    return one_round


def import_dsse():
    try:
        import DSSE
        return DSSE
    except ImportError as e:
        return f"missing ({e}); pip install dsse"


def dsse_rounds(dsse, agents: int, size: int, steps: int):
    """A round maker of DSSE on a ``size x size`` grid with ``agents`` drones (see :func:`best_rate`)."""
    with contextlib.redirect_stdout(io.StringIO()):          # DSSE prints on every reset
        env = dsse.DroneSwarmSearch(grid_size=size, drone_amount=agents, timestep_limit=256,
                                    render_mode="ansi")
        env.reset()
    names = list(env.possible_agents)
    rng = np.random.default_rng(0)

    def done(result) -> bool:
        return any(result[2].values()) or any(result[3].values())

    def reset():
        with contextlib.redirect_stdout(io.StringIO()):
            env.reset()

    def one_round():
        moves = rng.integers(0, 9, (steps, agents)).tolist()
        actions = [dict(zip(names, m)) for m in moves]
        return _timed_loop(env.step, actions, done, reset)

    return one_round


# ------------------------------------------------------------------ one step, layer by layer
def breakdown(scenario, config: EnvConfig, pg, steps: int, repeat: int,
              fast: EnvConfig | None = None) -> list[tuple[str, float]]:
    """Microseconds per step of case 1's single env, layer by layer (see the docstring),
    and with ``fast`` (the kernels' config) its whole step."""
    rng = np.random.default_rng(0)
    moves = rng.integers(0, 9, (steps, 2)).tolist()
    env = SarParallelEnv(scenario, config)
    env.reset(seed=0)
    core, sim = env.core, env.core.sim
    actions = [dict(zip(env.possible_agents, m)) for m in moves]

    def loop(step, done, reset, items):
        def one_round():
            reset()
            return _timed_loop(step, items, done, reset)
        return one_round

    def again():
        env.reset(seed=0)

    rounds = [
        ("simulator step (Simulation.step_moves)",
         loop(lambda m: sim.step_moves(m, check=False), lambda r: sim.step_count >= core.max_steps,
              again, moves)),
        ("+ rewards, observation buffer (EnvCore.step)",
         loop(lambda m: core.step(m, check=False), lambda r: r[1] or r[2], again, moves)),
        ("+ the windows (EnvCore.observations)",
         loop(lambda m: (core.step(m, check=False), core.observations())[0],
              lambda r: r[1] or r[2], again, moves)),
        ("whole SarParallelEnv.step", loop(env.step, lambda r: not env.agents, again, actions)),
    ]
    if fast is not None:
        fenv = SarParallelEnv(scenario, fast)
        fenv.reset(seed=0)
        fenv.step(dict.fromkeys(fenv.possible_agents, 0))     # untimed: compiles the kernels
        fcore = fenv.core
        rounds.append(("kernels numba: EnvCore.step_windows (no dicts)",
                       loop(fcore.step_windows, lambda r: r[1] or r[2], lambda: fenv.reset(seed=0),
                            moves)))
        rounds.append(("whole SarParallelEnv.step, kernels numba",
                       loop(fenv.step, lambda r: not fenv.agents, lambda: fenv.reset(seed=0), actions)))
    if not isinstance(pg, str):
        _, Pogema, GridConfig = pg
        penv = Pogema(grid_config=GridConfig(num_agents=2, size=32, obs_radius=5, density=0.3,
                                             seed=0, max_episode_steps=256))
        count = [0]

        def pdone(result) -> bool:
            count[0] += 1
            return count[0] % 256 == 0 or all(result[2]) or all(result[3])

        pmoves = rng.integers(0, 5, (steps, 2)).tolist()
        rounds.append(("POGEMA whole step", loop(penv.step, pdone, lambda: penv.reset(seed=0), pmoves)))
    rates = best_rates([r for _, r in rounds], repeat)
    return [(name, 1e6 / rate) for (name, _), rate in zip(rounds, rates)]


# ------------------------------------------------------------------ the table
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps per round (single envs)")
    parser.add_argument("--vector-steps", type=int, default=200,
                        help="batched steps per round of the vector envs (< the episode length)")
    parser.add_argument("--worlds", type=int, default=64, help="B, the vector envs' worlds")
    parser.add_argument("--repeat", type=int, default=3, help="rounds; the best is reported")
    parser.add_argument("--quick", action="store_true", help="1000 steps, 50 batched steps")
    args = parser.parse_args()
    steps = 1000 if args.quick else args.steps
    vsteps = 50 if args.quick else args.vector_steps
    rep, b = args.repeat, args.worlds
    pg, dsse = import_pogema(), import_dsse()
    print(f"numpy {np.__version__}; POGEMA: {pg if isinstance(pg, str) else pg[0].__version__}; "
          f"DSSE: {dsse if isinstance(dsse, str) else 'DSSE 1.x (' + dsse.__name__ + ')'}")
    print(f"CPU time, best of {rep} x {steps} steps (vector envs: {rep} x {vsteps} x B = {b}), "
          "pre-drawn random actions, resets not timed")
    peers, ten = load_scenario(PEERS), load_scenario(TEN)
    ego = EnvConfig(obs_radius=5)
    fast = EnvConfig(obs_radius=5, kernels="numba") if importlib.util.find_spec("numba") else None
    print("numba: " + (importlib.import_module("numba").__version__ if fast else
                       'missing (pip install -e ".[fast]"): no kernels rows'))
    rows: list[tuple] = []          # (case, env, agents, grid, obs, env steps/s, ratio base)

    def add(case, name, agents, grid, obs, rate, base=None):
        rows.append((case, name, agents, grid, obs, rate, base))
        return rate

    # each case's environments with their rounds interleaved: the ratios under one load
    case1 = [("saropt SarParallelEnv", "window r=5", single_rounds(peers, ego, steps)),
             ("saropt SarParallelEnv", "full maps", single_rounds(peers, EnvConfig(), steps))]
    if fast:
        case1.append(("saropt SarParallelEnv numba", "window r=5", single_rounds(peers, fast, steps)))
    if not isinstance(pg, str):
        case1.append(("POGEMA", "window r=5", pogema_rounds(pg, 2, 32, steps)))
    if not isinstance(dsse, str):
        case1.append(("DSSE", "position + map", dsse_rounds(dsse, 2, 32, steps)))
    rates = best_rates([r for _, _, r in case1], rep)
    single = rates[0]
    single_fast = rates[2] if fast else None
    for k, ((name, obs, _), rate) in enumerate(zip(case1, rates)):
        add(1, name, 2, "32 x 32", obs, rate, single if k else None)
    ten_steps = max(steps // 5, 200)
    case2 = [("saropt SarParallelEnv", "100 x 100", "window r=5", single_rounds(ten, ego, ten_steps))]
    if fast:
        case2.append(("saropt SarParallelEnv numba", "100 x 100", "window r=5",
                      single_rounds(ten, fast, ten_steps)))
    if not isinstance(pg, str):
        case2.append(("POGEMA", "64 x 64", "window r=5", pogema_rounds(pg, 10, 64, steps)))
    if not isinstance(dsse, str):
        case2.append(("DSSE", "40 x 40", "position + map", dsse_rounds(dsse, 10, 40, steps)))
    rates = best_rates([r for *_, r in case2], rep)
    for k, ((name, grid, obs, _), rate) in enumerate(zip(case2, rates)):
        add(2, name, 10, grid, obs, rate, rates[0] if k else None)
    # the vector envs and their single env, rounds interleaved: the ratio in one load
    small = max(1, b // 8)
    rounds3 = [single_rounds(peers, ego, steps),
               vector_rounds(peers, ego, b, vsteps, gym_api=False),
               vector_rounds(peers, ego, b, vsteps, gym_api=True),
               vector_rounds(peers, ego, small, vsteps, gym_api=False)]
    if fast:
        rounds3 += [single_rounds(peers, fast, steps),
                    vector_rounds(peers, fast, b, vsteps, gym_api=False),
                    vector_rounds(peers, fast, b, vsteps, gym_api=True),
                    vector_rounds(peers, fast, small, vsteps, gym_api=False)]
    single3, vec, gym, vec_small, *fast3 = best_rates(rounds3, rep)
    add(3, "saropt SarParallelEnv", 2, "32 x 32", "window r=5", single3)
    if fast:
        add(3, "saropt SarParallelEnv numba", 2, "32 x 32", "window r=5", fast3[0], single3)
        add(3, f"saropt SarBatchedParallelEnv B={b} numba", 2, "32 x 32", "window r=5", fast3[1],
            fast3[0])
        add(3, f"saropt SarVectorEnv B={b} numba", 2, "32 x 32", "window r=5", fast3[2], fast3[0])
    add(3, f"saropt SarBatchedParallelEnv B={b}", 2, "32 x 32", "window r=5", vec, single3)
    add(3, f"saropt SarVectorEnv B={b}", 2, "32 x 32", "window r=5", gym, single3)
    tens3, vec10 = best_rates([single_rounds(ten, ego, max(steps // 5, 200)),
                               vector_rounds(ten, ego, b, max(vsteps // 4, 10), gym_api=False)], rep)
    add(3, "saropt SarParallelEnv", 10, "100 x 100", "window r=5", tens3)
    add(3, f"saropt SarBatchedParallelEnv B={b}", 10, "100 x 100", "window r=5", vec10, tens3)
    parts = breakdown(peers, ego, pg, max(steps // 2, 500), rep, fast)
    print_table(rows)
    print("\none step of case 1's single env (window r=5), layer by layer (CPU us per step):")
    for name, us in parts:
        print(f"  {name:48s} {us:7.1f}")
    print_cost_model(single3, {small: vec_small, b: vec})
    if fast:
        print_cost_model(fast3[0], {small: fast3[3], b: fast3[1]}, "kernels numba")
    print_targets(rows, single, single3, vec, gym, single_fast, fast3 if fast else None)


def print_table(rows) -> None:
    print(f"\n| case | env | agents | grid | observation | env steps/s | agent-steps/s | saropt / peer |")
    print("|---|---|---:|---|---|---:|---:|---:|")
    for case, name, agents, grid, obs, rate, base in rows:
        if base is None:
            ratio = ""
        elif name.startswith("saropt"):
            ratio = f"{rate / base:.2f} (this / single)" if case == 3 else f"{base / rate:.2f} (window / this)"
        else:
            ratio = f"{base / rate:.2f}"
        print(f"| {case} | {name} | {agents} | {grid} | {obs} | {rate:,.0f} | {rate * agents:,.0f} | {ratio} |")


def print_cost_model(single: float, batched: dict[int, float], label: str = "") -> None:
    """The batched env's time per batched step as ``fixed + B x per world``, fitted to two B
    (case 3's rounds), and the limit of its ratio to the single env as B grows in that
    model: ``single step / per world`` (the cost per world does not fall with B)."""
    if len(batched) < 2:
        return
    (b0, r0), (b1, r1) = sorted(batched.items())
    t0, t1 = b0 / r0, b1 / r1                       # seconds per batched step
    per = (t1 - t0) / (b1 - b0)
    fixed = t0 - b0 * per
    head = (f"\ncase 1's SarBatchedParallelEnv.step_arrays{', ' + label if label else ''}, "
            f"per batched step (from B = {b0} and {b1}): ")
    if per <= 0:
        print(head + "no cost per world measured (the rates are too noisy)")
        return
    print(head + f"{fixed * 1e6:.0f} us + B x {per * 1e6:.1f} us; the single env's step: "
          f"{1e6 / single:.1f} us, so the ratio approaches {1 / (single * per):.1f} as B grows")


def print_targets(rows, single: float, single3: float, vec: float, gym: float,
                  single_fast: float | None = None, fast3: list[float] | None = None) -> None:
    pogema = [r[5] for r in rows if r[0] == 1 and r[1] == "POGEMA"]
    if pogema and single_fast is not None:
        ratio = single_fast / pogema[0]
        verdict = "met" if ratio >= 1.0 else "MISSED"
        print(f"\ntarget: saropt window r=5, kernels numba >= POGEMA env steps/s (2 agents, 32 x 32): "
              f"{single_fast:,.0f} / {pogema[0]:,.0f} = {ratio:.2f} -> {verdict}")
    if pogema:
        ratio = single / pogema[0]
        verdict = "met" if ratio >= 1.0 else "MISSED"
        print(f"\ntarget: saropt window r=5 >= POGEMA env steps/s (2 agents, 32 x 32): "
              f"{single:,.0f} / {pogema[0]:,.0f} = {ratio:.2f} -> {verdict}")
    else:
        print("\ntarget: saropt vs POGEMA not measured (POGEMA missing)")
    for name, rate in (("SarBatchedParallelEnv", vec), ("SarVectorEnv", gym)):
        ratio = rate / single3
        verdict = "met" if ratio >= 10.0 else "MISSED"
        print(f"target: {name} agent-steps/s >= 10 x the single env's: {ratio:.1f} x -> {verdict}")
    if fast3 is not None:
        for name, rate in (("SarBatchedParallelEnv", fast3[1]), ("SarVectorEnv", fast3[2])):
            ratio = rate / fast3[0]
            verdict = "met" if ratio >= 10.0 else "MISSED"
            print(f"target, both with kernels numba: {name} agent-steps/s >= 10 x the single "
                  f"env's: {ratio:.1f} x -> {verdict}")


if __name__ == "__main__":
    main()
