"""Environment steps per second with random actions (saropt.env, PettingZoo ParallelEnv).

Run as ``python benchmarks/bench_env.py [--steps N] [--repeat R] [--quick]``.  Two
cases: the built-in default scenario (40 x 25, 2 robots, 25 victims) and
``benchmarks/scenarios/ten_robots_100x100_env.yaml`` (100 x 100, 10 robots, 100
victims).  For each, random actions (drawn beforehand from a seeded generator, one
dict per step as a policy would hand them over) drive ``SarParallelEnv.step``;
an episode that ends is reset.  Printed per case, for the best of ``R`` rounds of
``N`` steps each (the round least disturbed by other processes on the machine):

* ``env``: ``step()`` calls per second (one call moves every robot), resets
  excluded, and the cost of one reset;
* ``agent-steps``: the same times the number of robots (PettingZoo's "turns");
* ``env+resets``: the same rounds, resets included;
* ``copies``: ``step()`` calls per second with ``EnvConfig(copy_observations=True)``
  (a new array per observation instead of read-only views of the env's buffer);
* ``simulation``: ``Simulation.step_moves`` alone (the physics, no observation,
  reward or dict), in episodes of the same length, for comparison.

A reference line first times a pure-Python loop and a small numpy operation (both
bound by the interpreter, like the environment), to compare machines.  The targets
are >= 20,000 steps/s (default) and >= 2,000 steps/s
(10 robots, 100 x 100) on one core; the process is single-threaded, run it with
``OMP_NUM_THREADS=1`` (numpy's small-array operations do not use threads anyway).
"""

from __future__ import annotations

import argparse
import time
import timeit
from pathlib import Path

import numpy as np

import saropt
from saropt.env import EnvConfig, SarParallelEnv
from saropt.world.scenario import default_scenario, load_scenario

HERE = Path(__file__).parent
CASES = {
    "default 40x25, 2 robots": lambda: default_scenario(),
    "100x100, 10 robots": lambda: load_scenario(HERE / "scenarios" / "ten_robots_100x100_env.yaml"),
}


def _round(env: SarParallelEnv, actions: list[dict], stepper) -> tuple[float, float, int]:
    """Seconds stepping, seconds resetting, number of resets, over ``actions``."""
    t_reset, resets = 0.0, 0
    t0 = time.process_time()
    for a in actions:
        stepper(a)
        if not env.agents:
            t1 = time.process_time()
            env.reset()
            t_reset += time.process_time() - t1
            resets += 1
    return time.process_time() - t0 - t_reset, t_reset, resets


def _env_rounds(env: SarParallelEnv, steps: int, repeat: int, seed: int) -> list:
    env.reset(seed=0)
    rng = np.random.default_rng(seed)
    agents = env.possible_agents
    rounds = []
    for _ in range(repeat):
        moves = rng.integers(0, 9, size=(steps, len(agents))).tolist()
        actions = [dict(zip(agents, m)) for m in moves]
        rounds.append(_round(env, actions, env.step))
    return rounds


def bench(name: str, steps: int, repeat: int) -> dict:
    scenario = CASES[name]()
    env = SarParallelEnv(scenario)
    agents = env.possible_agents
    rounds = _env_rounds(env, steps, repeat, 0)
    best = min(rounds, key=lambda r: r[0])
    t_step, t_reset, resets = best
    reset_cost = sum(r[1] for r in rounds) / max(sum(r[2] for r in rounds), 1)
    copies = SarParallelEnv(scenario, EnvConfig(copy_observations=True))
    t_copies = min(r[0] for r in _env_rounds(copies, steps, repeat, 0))
    rng = np.random.default_rng(1)

    sim = env.core.sim
    sim.reset(0)
    horizon = env.core.max_steps
    sim_rounds = []
    for _ in range(repeat):
        moves = rng.integers(0, 9, size=(steps, len(agents)))
        elapsed = 0.0
        t0 = time.process_time()
        for m in moves:
            sim.step_moves(m)
            if sim.step_count == horizon:     # episodes as long as the env's, resets not timed
                elapsed += time.process_time() - t0
                sim.reset(int(rng.integers(2**31 - 1)))
                t0 = time.process_time()
        sim_rounds.append(elapsed + time.process_time() - t0)
    return {
        "case": name, "steps": steps,
        "env_steps_per_s": steps / t_step,
        "agent_steps_per_s": steps * len(agents) / t_step,
        "env_with_resets_per_s": steps / (t_step + t_reset),
        "resets": resets, "reset_ms": 1e3 * reset_cost,
        "copies_steps_per_s": steps / t_copies,
        "simulation_steps_per_s": steps / min(sim_rounds),
    }


def machine_reference() -> str:
    """Two timings that place this machine: a pure-Python loop and a small numpy operation."""
    loop = min(timeit.repeat("for i in range(10**6): pass", number=1, repeat=5))
    a = np.zeros(25)
    op = min(timeit.repeat(lambda: a + 1.0, number=20000, repeat=5)) / 20000
    return (f"machine reference: `for i in range(10**6): pass` {loop * 1e3:.1f} ms, "
            f"numpy a + 1.0 on 25 floats {op * 1e9:.0f} ns")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=None, help="steps per round (default 20000 / 4000)")
    parser.add_argument("--repeat", type=int, default=5, help="rounds per case; the best is reported")
    parser.add_argument("--quick", action="store_true", help="2000 / 500 steps, 3 rounds")
    args = parser.parse_args()
    print(machine_reference())
    print(f"saropt from {Path(saropt.__file__).parent}")
    print(f"{'case':26s} {'env steps/s':>12s} {'agent-steps':>12s} {'with resets':>12s} "
          f"{'reset ms':>9s} {'copies':>9s} {'simulation':>11s}")
    for name, default_steps in zip(CASES, (20000, 4000)):
        steps = args.steps or (default_steps // 10 if args.quick else default_steps)
        r = bench(name, steps, 3 if args.quick else args.repeat)
        print(f"{r['case']:26s} {r['env_steps_per_s']:12,.0f} {r['agent_steps_per_s']:12,.0f} "
              f"{r['env_with_resets_per_s']:12,.0f} "
              f"{r['reset_ms']:9.2f} {r['copies_steps_per_s']:9,.0f} "
              f"{r['simulation_steps_per_s']:11,.0f}")


if __name__ == "__main__":
    main()
