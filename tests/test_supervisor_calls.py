"""When the cooperative controller calls its supervisor (call_on, call_every) and the
paper's horizon (``supervisor.horizon: local``)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import small_scenario

from saropt.errors import InputError
from saropt.registry import build_controller
from saropt.simulation import simulate
from saropt.world.scenario import parse_scenario


def coop(steps: int = 20, faults: dict | None = None, **sup):
    data = small_scenario(controller="cooperative", solver="paths", steps=steps, faults=faults or {})
    data["supervisor"] = {"tau_int": 3, "horizon": 3, **sup}
    data["robots"][1]["start"] = [3, 2]      # close to robot 0: conflicts from the start
    return parse_scenario(data)


def calls(rec) -> list[int]:
    return [c.step for c in rec.supervisor_calls]


def conflict_steps(rec) -> list[int]:
    return [k for k in range(1, rec.positions.shape[0]) if rec.conflict[k]]


def test_defaults_are_the_papers_controller_run_for_run():
    base = simulate(coop())
    explicit = simulate(coop(call_on="conflict", call_every=1))
    assert calls(base) == calls(explicit) == conflict_steps(base)
    assert 0 < len(calls(base)) < 20          # some steps without a conflict: the test can fail
    assert (base.positions == explicit.positions).all()
    assert [c.objective for c in base.supervisor_calls] == [c.objective for c in explicit.supervisor_calls]


def test_always_calls_at_every_step():
    rec = simulate(coop(call_on="always"))
    assert calls(rec) == list(range(1, 21))


def test_always_every_3_calls_at_1_4_7():
    rec = simulate(coop(steps=10, call_on="always", call_every=3))
    assert calls(rec) == [1, 4, 7, 10]


def test_conflict_every_3_keeps_calls_at_least_3_apart():
    base = simulate(coop())
    rec = simulate(coop(call_every=3))
    # the pattern from the conflict steps of this run, by hand: first conflict, then the
    # next conflict step at least 3 after the last call
    expected, last = [], None
    for k in conflict_steps(rec):
        if last is None or k - last >= 3:
            expected.append(k)
            last = k
    assert calls(rec) == expected
    assert set(calls(rec)) <= set(conflict_steps(rec))
    assert len(calls(rec)) < len(calls(base))


def test_down_steps_are_not_calls():
    rec = simulate(coop(steps=10, call_on="always", call_every=3, faults={"supervisor_down": [[1, 2]]}))
    # step 1, 2 down (no call); 3 calls; then 6, 9
    assert calls(rec) == [3, 6, 9]


def test_local_horizon_is_the_longest_local_path():
    scn = coop(steps=8, horizon="local")
    seen = []

    def sink(problem, warm):
        seen.append((problem.horizon, max(len(p) - 1 for p in warm)))

    rec = simulate(scn, problem_sink=sink)
    assert seen and len(seen) == len(rec.supervisor_calls)
    # the warm start is the local paths repaired to the call's horizon, so H is its longest path
    assert all(h == max(w, 1) for h, w in seen)
    assert any(h != 3 for h, _ in seen)  # not the file's fixed horizon 3


def test_local_horizon_refused_for_pure_mpc():
    scn = coop(horizon="local")
    with pytest.raises(InputError, match="supervisor.horizon"):
        build_controller(scn, np.random.default_rng(0), controller="pure_mpc")


@pytest.mark.parametrize("bad, key", [({"call_every": 0}, "call_every"), ({"call_on": "often"}, "call_on"),
                                      ({"horizon": "long"}, "horizon"), ({"horizon": 31}, "horizon")])
def test_bad_call_options_name_the_key(bad, key):
    with pytest.raises(InputError, match=key):
        coop(**bad)
