"""The options table of docs/solvers.md is the one the backends' options models give."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field

from saropt.errors import InputError
from saropt.options_doc import (BEGIN, END, _replace_between, current_table, option_rows,
                                options_markdown)
from saropt.registry import SOLVERS

DOC = Path(__file__).resolve().parent.parent / "docs" / "solvers.md"


def test_the_table_in_docs_is_current():
    assert current_table(DOC) == options_markdown(), \
        "docs/solvers.md is stale: run `python -m saropt.options_doc docs/solvers.md`"


def test_every_option_of_every_backend_has_a_row():
    table = options_markdown()
    for name in SOLVERS.builtin_names():
        cls = SOLVERS.get_class(name)
        section = table.split(f"### `{name}` ")[1].split("\n### ")[0]
        for field in cls.Options.model_fields:
            assert f"| `{field}" in section, (name, field)


def test_nested_models_flatten_to_dotted_names_with_their_defaults():
    class Inner(BaseModel):
        model_config = ConfigDict(extra="forbid")
        depth: int = Field(3, ge=1, le=9, description="How deep.")
        engine: str = "highs"

    class Outer(BaseModel):
        work: int = Field(10, gt=0, description="The budget.")
        inner: Inner = Field(default_factory=Inner, description="More settings.")
        limit: float | None = None

    rows = {r["name"]: r for r in option_rows(Outer.model_json_schema())}
    assert list(rows) == ["work", "inner.depth", "inner.engine", "limit"]
    assert rows["inner.depth"]["type"] == "int in [1, 9]"
    assert rows["inner.depth"]["description"] == "How deep."
    assert rows["inner.engine"]["default"] == "highs"
    assert rows["work"]["type"] == "int > 0" and rows["limit"]["type"] == "float | null"


def test_the_markers_must_be_there_once():
    with pytest.raises(InputError, match="needs one"):
        _replace_between("no markers", "x", "f.md")
    assert _replace_between(f"a\n{BEGIN}\nold\n{END}\nb", "new\n", "f.md") == \
        f"a\n{BEGIN}\nnew\n{END}\nb"
