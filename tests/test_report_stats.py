"""The report's statistics and verdicts on small synthetic study folders.

The folders are written here with chosen per-seed outcomes (no simulation), so
that the expected verdicts are known: a clear effect in the paper's direction
agrees, a clear reversed one disagrees, a single seed or short runs give no
verdict, and every report has the rule, p-values, intervals and a Deviations
section.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from saropt.output import write_manifest
from saropt.studies.deviations import DEVIATIONS
from saropt.studies.report import write_report
from saropt.studies.results import RESULT_COLUMNS, write_results
from saropt.studies.stats import RULE

DATA = {"name": "synthetic", "grid": {"width": 10, "height": 10},
        "robots": [{"start": [0, 0], "perception_radius": 3, "eta": 0.1},
                   {"start": [9, 9], "perception_radius": 3, "eta": 0.3}]}


def outcome(ctrl: str, seed: int) -> dict:
    """Designed per-seed results: C covers more than S (the paper's way), A less than C (not the
    paper's way), C has more conflicts than S (not the paper's way), all find every victim."""
    base = 90.0 + 0.1 * seed
    final = {"cooperative": base, "selfish": base - 3.0 - 0.01 * seed, "acs": base - 1.0 - 0.05 * seed}[ctrl]
    conflicts = {"cooperative": 20 + seed, "selfish": 10 + seed // 2, "acs": 15}[ctrl]
    dt = {"cooperative": 0.05 + 0.001 * seed, "selfish": 0.01 + 0.0001 * seed, "acs": 1e-4}[ctrl]
    return {"final": final, "conflicts": conflicts, "dt": dt, "found": 4}


def _csv(header, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def write_run(folder: Path, scenario: str, ctrl: str, seed: int, steps: int, data: dict) -> dict:
    """One synthetic run folder (the files the report reads) and its results.csv row."""
    o = outcome(ctrl, seed)
    folder.mkdir(parents=True)
    pct = np.linspace(0.0, o["final"], steps + 1)
    rise = {lvl: (int(np.flatnonzero(pct >= lvl)[0]) if pct[-1] >= lvl else None)
            for lvl in (50, 70, 80, 85, 90)}
    victims = 4
    det_steps = [5 + v + (seed % 3) for v in range(victims)]
    found = np.array([sum(k >= d for d in det_steps) for k in range(steps + 1)])
    (folder / "timeseries.csv").write_text(_csv(
        ("step", "total_certainty", "certainty_percent", "victims_found", "victims_deceased",
         "decision_time_s", "conflict"),
        [(k, pct[k], pct[k], found[k], 0, o["dt"], int(k < o["conflicts"])) for k in range(steps + 1)]))
    (folder / "trajectories.csv").write_text(_csv(
        ("step", "robot", "x", "y"), [(k, i, min(k, 9), 9 * i) for k in range(steps + 1) for i in (0, 1)]))
    health = [60.0 - 10 * v for v in range(victims)]
    (folder / "victims.csv").write_text(_csv(
        ("step", "victim", "x", "y", "health"),
        [(k, v, 2 + v, 5, health[v]) for k in range(steps + 1) for v in range(victims)]))
    np.savez_compressed(folder / "final_state.npz", certainty=np.full((10, 10), 0.9),
                        obstacles=np.zeros((10, 10), bool), initial_certainty=np.zeros((10, 10)),
                        victim_positions=np.array([[2 + v, 5] for v in range(victims)]),
                        victim_health=np.array(health))
    metrics = {"scenario": scenario, "controller": ctrl, "solver": "-", "seed": seed, "steps": steps,
               "robots": 2, "grid": [10, 10],
               "victims_total": victims, "final_certainty_percent": o["final"],
               "rise_times": {str(k): v for k, v in rise.items()}, "victims_found": o["found"],
               "victims_found_alive": o["found"], "victims_found_dead": 0, "victims_deceased": 0,
               "victims_deceased_before_found": 0,
               "detections": [{"victim": v, "robot": v % 2, "step": det_steps[v], "health": health[v]}
                              for v in range(victims)],
               "conflict_steps": o["conflicts"], "supervisor_calls": 0, "supervisor_failures": 0,
               "mean_decision_time_s": o["dt"], "mean_decision_cpu_s": o["dt"], "solver_stats": []}
    (folder / "metrics.json").write_text(json.dumps(metrics))
    (folder / "run.json").write_text(json.dumps({
        "name": str(folder), "scenario": scenario, "controller": ctrl, "solver": "-", "seed": seed,
        "steps": steps, "fingerprint": "x", "wall_time_s": 1.0,
        "scenario_data": dict(data, controller=ctrl, seed=seed, steps=steps)}))
    row = {"scenario": scenario, "controller": ctrl, "solver": "-", "seed": seed, "steps": steps,
           "final_certainty_percent": o["final"], "victims_total": victims, "victims_found": o["found"],
           "victims_found_alive": o["found"], "victims_found_dead": 0, "victims_deceased": 0,
           "victims_deceased_before_found": 0, "conflict_steps": o["conflicts"], "supervisor_calls": 0,
           "supervisor_failures": 0, "mean_decision_time_s": o["dt"], "mean_decision_cpu_s": o["dt"],
           "wall_time_s": 1.0}
    row.update({f"r{k}": v for k, v in rise.items()})
    return row


def synthetic_study(out: Path, seeds, steps=300, scenarios=None, info=None) -> Path:
    """A study folder: ``scenarios`` maps a name to (controllers, scenario data)."""
    scenarios = scenarios or {"general": (("cooperative", "selfish", "acs"), DATA)}
    rows = []
    for scn, (ctrls, data) in scenarios.items():
        for ctrl in ctrls:
            for seed in seeds:
                name = f"{scn}/{ctrl}/seed{seed:03d}"
                row = write_run(out / name, scn, ctrl, seed, steps, data)
                run_info = json.loads((out / name / "run.json").read_text())
                (out / name / "run.json").write_text(json.dumps(dict(run_info, name=name)))
                write_manifest(out / name)
                rows.append(dict(row, run_dir=name))
    assert set(rows[0]) == set(RESULT_COLUMNS)
    write_results(out, rows)
    (out / "study.json").write_text(json.dumps(dict({"name": "synthetic"}, **(info or {}))))
    return out


def claims(out: Path) -> dict[str, dict]:
    with open(out / "report" / "claims.csv", newline="") as fh:
        return {r["key"]: r for r in csv.DictReader(fh)}


def comparisons(out: Path) -> list[dict]:
    with open(out / "report" / "comparisons.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_verdicts_follow_the_rule_on_designed_effects(tmp_path):
    out = synthetic_study(tmp_path / "s", range(1, 13))
    md = write_report(out).read_text()
    c = claims(out)
    assert c["cov_coop_selfish"]["verdict"] == "agrees"       # C > S on every seed
    assert c["cov_acs"]["verdict"] == "disagrees"             # the paper: A > C; here A < C
    assert c["conflicts"]["verdict"] == "disagrees"           # the paper: C < S; here C > S
    assert c["found_equal"]["verdict"] == "agrees"            # identical counts, inside 1 victim
    # the right direction, but a ratio of about 5 against the paper's 1.41, and 10 steps
    # against the paper's 30: the paper's effect lies outside the interval
    assert c["time_selfish"]["verdict"] == "agrees in direction only"
    assert c["rise80"]["verdict"] == "agrees in direction only"
    assert c["cov_above_80"]["verdict"] == "agrees"
    # the paper's 14.4 % is marked as its own inconsistency
    assert "30/208" in c["rise80"]["note"]
    rows = comparisons(out)
    for r in rows:
        if r["p"]:
            assert float(r["p_holm"]) >= float(r["p"]) - 1e-12
            assert float(r["ci_low"]) <= float(r["diff"]) + 1e-9 <= float(r["ci_high"]) + 2e-9
    # Holm within each family: the smallest raw p of a family times the family's distinct tests
    fams = {}
    for r in rows:
        if r["p"] and r["duplicate"] == "0":
            fams.setdefault(r["family"], []).append(r)
    assert "constants" in fams and "table4" in fams
    for fam in fams.values():
        low = min(fam, key=lambda r: float(r["p"]))
        assert float(low["p_holm"]) == pytest.approx(min(1.0, len(fam) * float(low["p"])), rel=1e-5)
    # a test repeated by a later claim is not counted again and keeps its first family
    dup = [r for r in rows if r["duplicate"] == "1"]
    assert dup and all(r["family"] != r["key"] for r in dup)
    assert RULE[:40] in md and "Holm" in md and "p = " in md
    # the findings against the paper are listed at the top, each test once
    top = md[md.index("## Verdicts at a glance"):md.index("## Scenario")]
    assert "**Significant against the paper**" in top and "final: A vs C" in top
    assert "## Deviations from the paper" in md
    assert all(d.topic in md for d in DEVIATIONS)
    assert "### Table 4 and Table 5 beside the paper" in md


def test_a_single_seed_gets_no_verdict(tmp_path):
    out = synthetic_study(tmp_path / "one", [1])
    md = write_report(out).read_text()
    verdicts = {r["verdict"] for r in claims(out).values()}
    assert verdicts <= {"not tested", "frequency only"}
    assert "single seed" in md
    assert not any(f"**{v}**" in md for v in ("agrees", "disagrees", "partly", "inconclusive"))


@pytest.mark.slow
def test_too_few_seeds_or_short_runs_are_not_tested(tmp_path):
    few = synthetic_study(tmp_path / "few", range(1, 5))
    write_report(few)
    assert {r["verdict"] for r in claims(few).values()} <= {"not tested", "frequency only"}
    short = synthetic_study(tmp_path / "short", range(1, 13), steps=30)
    write_report(short)
    rows = comparisons(short)
    assert rows and all("runs of 30 steps" in r["not_tested"] for r in rows)
    assert {r["verdict"] for r in claims(short).values()} == {"not tested"}


@pytest.mark.slow
def test_variants_borrow_runs_and_claims_are_compared_across_scenarios(tmp_path):
    faulty = dict(DATA, faults={"solver_error_rate": 0.5})
    scenarios = {"base": (("cooperative", "selfish", "acs"), DATA),
                 "variant": (("cooperative",), dict(DATA, supervisor={"tau_int": 15})),
                 "base-faults": (("cooperative",), faulty)}
    out = synthetic_study(tmp_path / "v", range(1, 13), scenarios=scenarios,
                          info={"borrow": {"variant": "base"}})
    md = write_report(out).read_text()
    c = claims(out)
    # the variant's cooperative runs are judged against the borrowed selfish and ACS runs
    assert c["cov_coop_selfish"]["where"] in ("general (base)", "general (variant)")
    keys = [k for k, r in c.items() if "variant" in r["where"]]
    assert "cov_coop_selfish" in {k for k in c} and keys
    assert "Runs of selfish, acs are those of scenario `base`" in md
    assert "## Claims across scenarios" in md and "**variant**: survive:" in md
    # the faulty cooperative runs are compared with the intact scenario's
    robust = [r for r in c.values() if r["key"] == "robustness"]
    assert robust and "(base)" in robust[0]["where"] and "C with faults" in robust[0]["comparisons"]
    assert "the cooperative runs of scenario `base-faults`" in md


# --- figures ----------------------------------------------------------------------------------


def _groups(tmp_path, seeds):
    from saropt.studies import aggregate as agg

    out = synthetic_study(tmp_path / f"fig{len(seeds)}", seeds)
    return agg.group_runs(agg.load_runs(out))


def test_decision_time_labels_do_not_collide(tmp_path):
    import matplotlib.pyplot as plt
    from matplotlib.text import Annotation

    from saropt.studies.figures import decision_plot, label_colours

    groups = _groups(tmp_path, range(1, 7))
    fig = decision_plot(groups, label_colours(groups), "t")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer) for t in fig.axes[0].texts if isinstance(t, Annotation)]
    assert len(boxes) == len(groups)
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (i, j)
    plt.close(fig)


@pytest.mark.parametrize("n", [1, 6])
def test_conflicts_chart_shows_the_distribution_without_error_bars(tmp_path, n):
    import matplotlib.pyplot as plt
    from matplotlib.container import ErrorbarContainer
    from matplotlib.patches import PathPatch

    from saropt.studies.figures import MIN_BOX, conflicts_plot, label_colours

    groups = _groups(tmp_path, range(1, n + 1))
    fig = conflicts_plot(groups, label_colours(groups), "t")
    ax = fig.axes[0]
    assert not any(isinstance(c, ErrorbarContainer) for c in ax.containers)
    assert ax.get_ylim()[0] >= 0
    boxes = [p for p in ax.patches if isinstance(p, PathPatch)]
    assert len(boxes) == (len(groups) if n >= MIN_BOX else 0)  # no box plot for a single run
    points = sum(len(line.get_xdata()) for line in ax.lines if line.get_marker() in ("o", "."))
    assert points == n * len(groups)
    plt.close(fig)


def test_no_box_plot_for_a_single_run():
    import matplotlib.pyplot as plt
    from matplotlib.patches import PathPatch

    from saropt.studies.figures import _boxes

    fig, ax = plt.subplots()
    five = np.array([3.0, 5.0, 8.0, 13.0, 21.0])
    _boxes(ax, [five, five], ["one run", "four runs"], ["C0", "C1"], "step", runs=[1, 4])
    assert len([p for p in ax.patches if isinstance(p, PathPatch)]) == 1  # only the 4-run label
    plt.close(fig)


def test_decision_times_compare_in_cpu_seconds_when_every_run_has_them(tmp_path):
    """The comparisons take the CPU column when every run recorded it, else the wall clock."""
    from saropt.studies.aggregate import Group, RunData, decision_column

    def group(cpu):
        rows = [{"scenario": "s", "controller": "c", "solver": "-", "seed": str(k),
                 "mean_decision_time_s": "0.5", "mean_decision_cpu_s": v} for k, v in enumerate(cpu)]
        return Group("s", "c", "c", "-", [RunData(r, tmp_path) for r in rows])

    assert decision_column([group(["0.1", "0.2"]), group(["0.3"])]) == "mean_decision_cpu_s"
    assert decision_column([group(["0.1", ""]), group(["0.3"])]) == "mean_decision_time_s"
    assert group(["0.1", "0.2"]).values(decision_column([group(["0.1"])])).tolist() == [0.1, 0.2]


NOT_KEPT = "*The run folders of this study are not kept"


def without_note(md: str) -> str:
    """report.md without the paragraph a re-judged report adds (its run folders not kept)."""
    return "\n".join(line for line in md.split("\n\n") if not line.startswith(NOT_KEPT))


@pytest.mark.slow
def test_claims_judged_from_stored_tables_equal_those_from_the_run_folders(tmp_path):
    """The claims are judged one way, from the tables: re-judging a study whose run folders
    are gone gives its claim tables byte for byte, and report.md but for the note."""
    import shutil

    out = synthetic_study(tmp_path / "s", range(1, 9))
    write_report(out)
    names = ("claims.csv", "comparisons.csv", "outcomes.csv", "report.md")
    first = {n: (out / "report" / n).read_text() for n in names}
    for d in [p for p in out.iterdir() if p.is_dir() and p.name != "report"]:
        shutil.rmtree(d)  # the run folders are not kept, the tables are
    md = write_report(out).read_text()
    again = {n: (out / "report" / n).read_text() for n in names}
    assert NOT_KEPT in md and "## Scenario general" in md
    assert first["report.md"] != again["report.md"]
    first["report.md"], again["report.md"] = (without_note(t) for t in (first["report.md"], md))
    for n in names:
        assert first[n] == again[n], n
    assert len(comparisons(out)) > 0


def test_seeds_that_give_identical_runs_test_nothing():
    from saropt.studies.claims import general_claims, judge
    from saropt.studies.outcomes import Scene

    row = {"final": 90.0, "found": 4.0, "deceased": 0.0, "conflicts": 3.0, "r80": 200.0}
    values = {c: {s: dict(row, final=row["final"] + (1.0 if c == "cooperative" else 0.0))
                  for s in range(1, 21)} for c in ("cooperative", "selfish")}
    scene = Scene("still", values, 300)
    assert not scene.varies() and scene.n_eff == 1
    claims = judge(general_claims(scene))
    assert claims and all(c.verdict == "not tested" for c in claims)
    assert all("effective n = 1" in p.reason for c in claims for p in c.parts)


def test_layouts_of_a_case_pool_with_the_layout_as_the_unit():
    from saropt.studies.claims import case_claims, judge
    from saropt.studies.outcomes import Scene, pool_layouts

    scenes = {}
    for k in range(1, 7):
        values = {"selfish": {1: {"final": 50.0 + k, "gained": 10.0, "a2_E2": 0.0},
                              2: {"final": 52.0 + k, "gained": 12.0, "a2_E2": 1.0}},
                  "cooperative": {1: {"final": 60.0 + k, "gained": 20.0, "a2_E2": 1.0},
                                  2: {"final": 60.0 + k, "gained": 20.0, "a2_E2": 1.0}}}
        scenes[f"case4-L{k}"] = Scene(f"case4-L{k}", values, 10, case=4)
    pooled = pool_layouts(scenes)
    assert list(pooled) == ["case4-layouts"]
    p = pooled["case4-layouts"]
    assert p.values["selfish"][3]["final"] == pytest.approx(54.0)     # mean of 53 and 55
    assert p.values["selfish"][3]["a2_E2"] == 0.0                     # holds in 1 of 2 runs
    assert p.values["cooperative"][3]["a2_E2"] == 1.0
    claims = {c.key: c for c in judge(case_claims(4, p))}
    cert = claims["case4_certainty"].parts[0]
    assert cert.n == 6 and cert.tested and cert.diff == pytest.approx(9.0)
    assert claims["case4_a2_E2"].story[0].n == 6 and claims["case4_a2_E2"].verdict == "agrees"
