"""docs/scenario-keys.md and docs/study-format.md are the pages generated from the schemas."""

from __future__ import annotations

from pathlib import Path

import pytest

from saropt.schema_docs import PAGES, schema_rows
from saropt.studies.spec import StudySpec
from saropt.world.scenario import scenario_schema

DOCS = Path(__file__).resolve().parent.parent / "docs"


@pytest.mark.parametrize("name", list(PAGES))
def test_committed_page_is_the_generated_one(name):
    committed = (DOCS / name).read_text(encoding="utf-8")
    assert committed == PAGES[name](), (f"docs/{name} is stale: run "
                                        "`python -m saropt.schema_docs docs`")


def test_every_scenario_key_has_a_row_with_its_default():
    rows = {key: (typ, default) for key, typ, default, _, _ in schema_rows(scenario_schema())}
    assert rows["grid.width"][1] == rows["robots"][1] == "required"
    assert rows["robots[].eta"][0] == "number in (0, 1]"
    assert rows["supervisor.tau_int"] == ("integer >= 0", "`30`")
    assert rows["solver"][1] == '`"paths"`'


def test_every_study_key_is_described():
    rows = list(schema_rows(StudySpec.model_json_schema(by_alias=True)))
    assert {"name", "base", "seeds", "controllers", "offline.solvers", "scenarios[].overrides"} <= \
        {r[0] for r in rows}
    assert [r[0] for r in rows if not r[3]] == []
