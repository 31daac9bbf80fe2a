"""The documentation: docs/ covers the model, the profiles and the deviations; nothing cites outside files."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from saropt.world.profiles import PAPER_MAX_EVALUATIONS, PROFILES
from saropt.studies.deviations import DEVIATIONS
from saropt.studies.spec import load_study

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
SKIP = {".git", "__pycache__", ".pytest_cache", "saropt.egg-info", ".venv", "saropt-out"}


def text_files():
    for path in sorted(REPO.rglob("*")):
        rel = path.relative_to(REPO)
        if path.is_dir() or any(part in SKIP or part.startswith(".tmp") for part in rel.parts):
            continue
        if path.suffix in {".png", ".npz", ".pyc"}:
            continue
        try:
            yield rel, path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue


def test_model_doc_numbers_every_equation_as_the_paper():
    text = (DOCS / "model.md").read_text()
    for k in range(1, 14):
        assert f"({k})" in text, k
    for sub in "abcd":
        assert f"(12{sub})" in text
    for word in ("choice", "deviation", "inconsistenc"):
        assert word in text.lower()


def test_deviations_doc_lists_every_reported_deviation_and_sensitivity_variant():
    text = (DOCS / "deviations.md").read_text().lower()
    for d in DEVIATIONS:
        assert d.topic.split(",")[0].lower() in text, d.topic
        if d.variant:
            assert f"`{d.variant}`" in text
    study = load_study(REPO / "studies" / "sensitivity.yaml")
    for name, _, _ in study.scenarios[1:]:
        assert f"`{name}`" in text, name


def test_profiles_doc_gives_every_key_the_paper_profile_sets():
    text = (DOCS / "profiles.md").read_text()

    def keys(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict) and k not in ("e_v", "solver_options"):
                yield from keys(v, f"{prefix}{k}.")
            else:
                yield f"{prefix}{k}"

    for key in keys(PROFILES["paper"]):
        assert key.split(".")[-1] in text, key
    assert f"max_evaluations: {PAPER_MAX_EVALUATIONS}" in text
    assert "| what | key | `saropt` (default) | `paper` |" in text


@pytest.mark.parametrize("doc", ["README.md", "docs/model.md", "docs/profiles.md", "docs/deviations.md",
                                 "studies/README.md", "studies/results/README.md"])
def test_relative_links_stay_inside_the_repository(doc):
    path = REPO / doc
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text()):
        if re.match(r"[a-z]+://", target):
            continue
        resolved = (path.parent / target).resolve()
        assert resolved.is_relative_to(REPO) and resolved.exists(), (doc, target)


def test_nothing_cites_the_design_note_outside_the_repository():
    needle = "design" + ".md"
    hits = [str(rel) for rel, text in text_files() if needle in text.lower()]
    assert hits == []


def test_deviations_table_of_the_docs_is_rendered_from_the_data_file():
    from saropt.studies.deviations import docs_table

    assert docs_table() in (DOCS / "deviations.md").read_text(), (
        "run: python -m saropt.studies.deviations docs/deviations.md")
