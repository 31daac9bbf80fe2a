"""The committed study reports are what ``saropt report`` renders from the committed tables.

The run folders of studies/results/ are not committed, so ``saropt report`` judges the
claims again from the stored tables (:func:`saropt.studies.report.rejudge`); rendering a
copy of a committed folder must give back its report.md and claim tables byte for byte.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from saropt.output import manifest_problems
from saropt.studies.report import write_report

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "studies" / "results"
FOLDERS = sorted(str(p.parent.relative_to(RESULTS)).removesuffix("/report")
                 for p in RESULTS.rglob("report.md"))
TABLES = ("report.md", "claims.csv", "comparisons.csv", "outcomes.csv")
FAST = ("cases/case1", "solvers")


def _render(name: str, tmp_path: Path, monkeypatch) -> tuple[Path, Path]:
    """(the committed report folder, the re-rendered one) of the study folder ``name``."""
    copy = tmp_path / name
    shutil.copytree(RESULTS / name, copy)
    monkeypatch.chdir(ROOT)  # the study file named in study.json is found from here
    written = write_report(copy).parent
    return RESULTS / name / written.relative_to(copy), written


def _same(committed: Path, written: Path) -> None:
    for f in TABLES:
        assert (written / f).read_text(encoding="utf-8") == \
            (committed / f).read_text(encoding="utf-8"), f"{committed / f} is not what is rendered"


@pytest.mark.parametrize("name", FAST)
def test_a_committed_report_is_rendered_again_from_its_tables(name, tmp_path, monkeypatch):
    committed, written = _render(name, tmp_path, monkeypatch)
    _same(committed, written)


@pytest.mark.slow
@pytest.mark.parametrize("name", [f for f in FOLDERS if f not in FAST])
def test_every_committed_report_is_rendered_again_from_its_tables(name, tmp_path, monkeypatch):
    committed, written = _render(name, tmp_path, monkeypatch)
    _same(committed, written)


def test_the_solver_study_report_has_its_performance_profile(tmp_path, monkeypatch):
    """Dolan-More profiles, shifted geometric means and the solved counts per budget, from the
    stored offline comparison, beside the committed measures table."""
    committed, written = _render("solvers", tmp_path, monkeypatch)
    md = (written / "report.md").read_text(encoding="utf-8")
    assert "### Performance profiles and shifted geometric means" in md
    assert "![performance profiles](performance_profile.png)" in md
    assert "SGM CPU time [s] (shift 1 s)" in md and "charged the setting's wall-clock limit" in md
    assert "solved within 1e-06" in md and "solved within 1 %" in md
    assert (written / "performance_profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (written / "performance_measures.csv").read_text(encoding="utf-8") == \
        (committed / "performance_measures.csv").read_text(encoding="utf-8")
    again = write_report(written.parent).read_text(encoding="utf-8")
    assert again == md  # rendering a rendered report changes nothing


@pytest.mark.parametrize("name", ["cases/case1_layouts", "cases/case2_layouts", "cases/case3_layouts", "cases/case5_layouts",
                                  "sensitivity"])
def test_rejudged_ranks_are_ranks_within_each_scenario(name):
    """Per scenario and seed the controllers' ranks are a ranking of them (they sum to
    k (k + 1) / 2), also where a variant borrows the selfish runs of its base scenario."""
    import csv
    from collections import defaultdict

    with open(RESULTS / name / "outcomes.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    groups: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in rows:
        groups[(r["scenario"], r["seed"])].append(float(r["rank"]))
    assert groups
    for key, ranks in groups.items():
        k = len(ranks)
        assert sum(ranks) == pytest.approx(k * (k + 1) / 2, abs=1e-4), key


@pytest.mark.parametrize("name", sorted(str(p.parent.relative_to(RESULTS))
                                        for p in RESULTS.rglob("manifest.json")))
def test_a_committed_manifest_matches_its_files(name):
    """A committed folder that carries a manifest lists its files as they are."""
    assert manifest_problems(RESULTS / name) == []


def test_rendering_a_folder_again_keeps_its_manifest_true(tmp_path, monkeypatch):
    committed, written = _render("cases/case1_layouts", tmp_path, monkeypatch)
    assert manifest_problems(written) == []
