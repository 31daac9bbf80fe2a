"""Scenario validation: strict keys, ranges, cross-checks; messages name the key."""

import copy

import pytest
from conftest import small_scenario

from saropt.errors import InputError
from saropt.world.layout import build_layout
from saropt.world.scenario import Scenario, default_scenario, parse_scenario
from saropt.checks import check_runnable
from saropt.simulation import seed_streams


def _err(data) -> str:
    with pytest.raises(InputError) as info:
        check_runnable(parse_scenario(data, "t.yaml"))
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_default_is_the_papers_general_case():
    scn = default_scenario()
    assert (scn.grid.width, scn.grid.height) == (40, 25)
    assert scn.victims.random_count + len(scn.victims.placed) == 25
    assert [tuple(r.start) for r in scn.robots] == [(0, 15), (12, 24)]  # Table 3, 0-based
    assert [(r.perception_radius, r.eta) for r in scn.robots] == [(6, 0.1), (4, 0.3)]
    assert scn.victims.stay_probability == 0.6
    hm = scn.victims.health_model
    assert (hm.alpha, hm.gamma, hm.critical) == (0.25, 1.0, 30)
    assert abs(hm.beta - 1 / 60) < 1e-9
    assert (scn.planner.lam, scn.planner.c1, scn.planner.c2) == (0.6, 2.0, 5.0)
    assert (scn.supervisor.tau_int, scn.supervisor.w1, scn.supervisor.w2) == (30, 1.0, 0.05)
    lay = build_layout(scn, seed_streams(scn.seed)["layout"])
    assert 0.09 <= lay.obstacles.mean() <= 0.11


@pytest.mark.parametrize(
    "path,value,needle",
    [
        (("robots", 0, "eta"), 0.0, "robots.0.eta"),
        (("robots", 0, "eta"), 1.5, "robots.0.eta"),
        (("robots", 1, "perception_radius"), -1, "robots.1.perception_radius"),
        (("victims", "stay_probability"), 1.2, "victims.stay_probability"),
        (("grid", "width"), 1, "grid.width"),
        (("steps",), -3, "steps"),
        (("controller",), "greedy", "controller"),
        (("solver",), "gurobi", "solver"),
        (("supervisor", "time_limit_s"), 0, "supervisor.time_limit_s"),
        (("robots", 0, "start"), [1, 99], "robots.0.start"),
        (("robots", 0, "start"), [5, 5], "robots.0.start"),
        (("victims", "placed", 0, "position"), [8, 2], "victims.placed.0.position"),
        (("victims", "placed", 0, "health"), 120, "victims.placed.0.health"),
        (("obstacles", "random_count"), 10000, "obstacles.random_count"),
        (("victims", "random_count"), 10000, "random_count"),
        (("initial_certainty", "default"), 2, "initial_certainty.default"),
    ],
)
def test_bad_values_name_the_key(path, value, needle):
    data = small_scenario()
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    msg = _err(data)
    assert needle in msg, msg


def test_unknown_key_is_rejected_by_name():
    data = small_scenario()
    data["robots"][0]["colour"] = "red"
    assert "robots.0.colour" in _err(data)
    assert "teleport" in _err(small_scenario(teleport=True))


def test_two_victims_in_one_cell():
    data = small_scenario()
    data["victims"]["placed"].append({"position": [2, 7], "health": 50})
    assert "already holds a victim" in _err(data)


def test_unknown_solver_lists_the_known_ones():
    msg = _err(small_scenario(solver="cplex"))
    assert "milp" in msg and "search" in msg


def test_gamma_condition_of_eq8():
    data = small_scenario()
    data["victims"]["health_model"] = {"alpha": 0.25, "beta": 0.1, "gamma": 1.0, "critical": 30}
    assert "gamma" in _err(data)


def test_empty_and_non_mapping():
    assert "empty" in _err(None)
    assert "mapping" in _err([1, 2])


def test_random_layout_keeps_free_cells_connected(small):
    from scipy import ndimage

    for seed in range(10):
        scn = Scenario.model_validate({**small.model_dump(by_alias=True), "seed": seed})
        lay = build_layout(scn, seed_streams(seed)["layout"])
        free = ~lay.obstacles
        n = ndimage.label(free, structure=[[1, 1, 1]] * 3)[1]
        assert n == 1
        assert not lay.obstacles[tuple(lay.victim_pos.T)].any()
        assert len({tuple(p) for p in lay.victim_pos}) == len(lay.victim_pos)


def test_regions_override_default(small):
    from saropt.world.layout import initial_uncertainty

    z = initial_uncertainty(small)
    assert z[0, 0] == pytest.approx(0.4) and z[11, 9] == pytest.approx(0.9)


def test_schema_is_json():
    import json

    schema = json.loads(json.dumps(Scenario.model_json_schema(by_alias=True)))
    fields = {f.alias or name for name, f in Scenario.model_fields.items()}
    assert set(schema["properties"]) == fields
    assert sorted(schema["required"]) == ["grid", "robots"]
    assert schema["additionalProperties"] is False
    robot = schema["$defs"]["Robot"]
    assert {"start", "perception_radius", "eta"} <= set(robot["properties"])


def test_dump_roundtrip(small):
    data = copy.deepcopy(small.model_dump(by_alias=True, mode="json"))
    assert parse_scenario(data) == small
