"""Time the local fuzzy controller: scikit-fuzzy reference vs the vectorised fast path.

Run as ``python benchmarks/bench_fuzzy.py [--quick]``.  Prints, from one run:

* ``ControlSystemSimulation.compute()`` per input (scikit-fuzzy's default
  settings, a distinct input each call so its result cache never hits);
* scikit-fuzzy's array mode per cell (one ``compute()`` for many cells);
* the fast path per single cell, per perception field of radius 6 (113 cells),
  and per 1000 cells;
* the ratios, and the largest difference between the two on the inputs timed.
"""

from __future__ import annotations

import argparse
import time
import timeit
import warnings

import numpy as np

from saropt.fuzzy.fast import priority
from saropt.fuzzy.membership import default_config
from saropt.fuzzy.reference import reference_priorities, reference_simulation


def _best(stmt, number: int, repeat: int) -> float:
    """Best time per call in seconds over ``repeat`` rounds of ``number`` calls."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def _field_inputs(rng: np.random.Generator, radius: float = 6.0) -> tuple[np.ndarray, ...]:
    """Fuzzy inputs of a perception field: victim-free cells plus two perceived victims."""
    ax = np.arange(-int(radius), int(radius) + 1)
    gx, gy = np.meshgrid(ax, ax, indexing="ij")
    r = np.hypot(gx, gy)
    r = r[r <= radius]
    cfg = default_config()
    e = np.full(r.size, cfg.e_v_floor)
    h = np.full(r.size, 100.0)
    for k, health in zip(rng.choice(r.size, 2, replace=False), (25.0, 70.0)):
        e[k], h[k] = 0.9 * np.exp(-r[k]), health
    c = 1.0 - 0.9 ** rng.integers(0, 6, r.size)
    return e, h, c


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    n_ref = 20 if args.quick else 60
    repeat = 5 if args.quick else 15

    rng = np.random.default_rng(0)
    cfg = default_config()

    # Reference: one compute() per input.
    e, h, c = rng.random(n_ref), 100 * rng.random(n_ref), rng.random(n_ref)
    sim = reference_simulation(cfg)
    ref_one = np.empty(n_ref)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        sim.input["e_v"], sim.input["h_v"], sim.input["c"] = 0.5, 50.0, 0.5
        sim.compute()  # warm-up
        t_compute = 0.0
        for i in range(n_ref):
            sim.input["e_v"], sim.input["h_v"], sim.input["c"] = e[i], h[i], c[i]
            t0 = time.perf_counter()
            sim.compute()
            t_compute += time.perf_counter() - t0
            ref_one[i] = sim.output["rho"]
    t_compute /= n_ref

    # Reference: array mode.
    field = _field_inputs(rng)
    n_field = field[0].size
    t0 = time.perf_counter()
    ref_field = reference_priorities(*field, cfg)
    t_array = (time.perf_counter() - t0) / n_field

    # Fast path.
    priority(*field, cfg)  # builds the per-config tables
    one = (np.array([0.3]), np.array([30.0]), np.array([0.5]))
    t_fast_one = _best(lambda: priority(*one, cfg), 200, repeat)
    t_fast_field = _best(lambda: priority(*field, cfg), 100, repeat)
    big = (rng.random(1000), 100 * rng.random(1000), rng.random(1000))
    t_fast_1000 = _best(lambda: priority(*big, cfg), 10, repeat)

    err = max(
        float(np.abs(priority(e, h, c, cfg) - ref_one).max()),
        float(np.abs(priority(*field, cfg) - ref_field).max()),
    )

    us = 1e6
    print(
        f"scikit-fuzzy ControlSystemSimulation.compute(), per input : {t_compute * us:10.1f} us  ({n_ref} inputs)"
    )
    print(
        f"scikit-fuzzy array mode, per cell                        : {t_array * us:10.1f} us  ({n_field} cells)"
    )
    print(f"fast priority(), one cell                                : {t_fast_one * us:10.1f} us")
    print(
        f"fast priority(), perception field of {n_field} cells           : {t_fast_field * us:10.1f} us"
        f"  ({t_fast_field / n_field * us:.2f} us per cell)"
    )
    print(
        f"fast priority(), 1000 cells                              : {t_fast_1000 * us:10.1f} us"
        f"  ({t_fast_1000 / 1000 * us:.2f} us per cell)"
    )
    print(
        f"ratio compute() per input / fast per cell (field)        : {t_compute / (t_fast_field / n_field):10.0f} x"
    )
    print(
        f"ratio array mode per cell / fast per cell (field)        : {t_array / (t_fast_field / n_field):10.0f} x"
    )
    print(f"max |fast - reference| on these inputs                   : {err:10.2e}")


if __name__ == "__main__":
    main()
