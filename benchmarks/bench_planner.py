"""Time the local planners: networkx Yen reference vs exact branch-and-bound, per call.

Run: ``python benchmarks/bench_planner.py [--calls N] [--repeats R] [--seed S]``.
Random priority maps on the [0, 100] scale with random obstacles; paper constants
(lam 0.6, c1 2, c2 5).  Times are the best of ``repeats`` passes over the same
instances (robust to a busy machine), in ms per call.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from saropt.planner.bnb import bnb_best_path
from saropt.planner.params import PlannerParams
from saropt.planner.yen import yen_best_path
from saropt.world.sensor import perception_mask


def make_instances(rng: np.random.Generator, radius: float, n: int, shape=(40, 40)):
    """``n`` random (rho, free, region, start) with 0-25 % obstacles and rho ~ U[0, 100]."""
    out = []
    for _ in range(n):
        free = rng.random(shape) >= rng.uniform(0.0, 0.25)
        start = (int(rng.integers(8, shape[0] - 8)), int(rng.integers(8, shape[1] - 8)))
        free[start] = True
        rho = np.where(free, rng.uniform(0.0, 100.0, shape), 0.0)
        out.append((rho, free, perception_mask(shape, start, radius), start))
    return out


def time_per_call(fn, instances, params: PlannerParams, repeats: int) -> tuple[float, list]:
    """Best-of-``repeats`` mean time per call (ms) and the results of the last pass."""
    best = float("inf")
    results: list = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        results = [fn(*inst, params) for inst in instances]
        best = min(best, (time.perf_counter() - t0) / len(instances))
    return best * 1e3, results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=30, help="instances per setting")
    parser.add_argument("--repeats", type=int, default=3, help="timing passes (best is kept)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)

    header = (
        f"{'r_p':>4} {'k':>3} {'planner':>12} {'ms/call':>9} {'yen/this':>9} {'len':>5}"
        f" {'nodes':>7} {'proven':>7} {'grade-yen':>10} {'>yen':>6}"
    )
    print(header)
    print("-" * len(header))
    for radius in (4.0, 6.0):
        instances = make_instances(rng, radius, args.calls)
        cap = int(radius) + 1  # paths of at most r_p moves, like Yen's to the field's rim
        runs = {
            "bnb": time_per_call(bnb_best_path, instances, PlannerParams(), args.repeats),
            f"bnb cap {cap}": time_per_call(
                bnb_best_path, instances, PlannerParams(max_length=cap), args.repeats
            ),
        }
        for k in (3, 5):
            params = PlannerParams(k_paths=k, method="yen")
            yen_ms, yen_res = time_per_call(yen_best_path, instances, params, 1)
            print(
                f"{radius:4.0f} {k:3d} {'yen':>12} {yen_ms:9.3f} {1.0:9.1f} "
                f"{np.mean([len(y.path) for y in yen_res]):5.1f} {'':>7} {'':>7} {0.0:10.2f} {'':>6}"
            )
            for name, (ms, res) in runs.items():
                gaps = np.array([b.grade - y.grade for b, y in zip(res, yen_res)])
                if name == "bnb":
                    assert gaps.min() >= -1e-9, "B&B below Yen: a bug"
                print(
                    f"{radius:4.0f} {k:3d} {name:>12} {ms:9.3f} {yen_ms / ms:9.1f} "
                    f"{np.mean([len(b.path) for b in res]):5.1f} "
                    f"{np.mean([b.nodes for b in res]):7.1f} "
                    f"{np.mean([b.proven_optimal for b in res]):7.0%} {gaps.mean():10.2f} "
                    f"{np.mean(gaps > 1e-9):6.0%}"
                )
    print(
        "\nms/call: best of the passes; B&B does not depend on k.  len: mean cells per path."
        "\ngrade-yen: mean grade(this) - grade(Yen, same k); >yen: share of calls strictly better."
        "\n'bnb cap c': B&B with max_length = c = r_p + 1 cells (may fall below Yen's best)."
    )


if __name__ == "__main__":
    main()
