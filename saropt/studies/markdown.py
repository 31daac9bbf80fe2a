"""The markdown of a report: number cells, tables and the sections of ``report.yaml``.

``report.yaml`` (package data) holds every text and markdown table of report.md as data
(its header says how); :func:`section` renders one of its sections, :func:`table` one of
its tables, :func:`cell` a single number.  A value that is None or not a finite number is
written ``-``, everywhere.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from functools import cache
from importlib import resources
from string import Formatter

import numpy as np

from saropt.metrics import RISE_LEVELS
from saropt.world.inputs import load_yaml_text

__all__ = ["expand_levels", "md_table", "number", "package_yaml", "section", "table", "texts"]


@cache
def package_yaml(name: str) -> dict:
    """The package data file ``saropt/studies/<name>`` read by the YAML 1.2 safe loader."""
    path = resources.files("saropt.studies").joinpath(*name.split("/"))
    return load_yaml_text(path.read_text("utf-8"), name)


def texts() -> dict:
    """The sections and tables of ``report.yaml``."""
    return package_yaml("report.yaml")


def _missing(v: object) -> bool:
    return v is None or (isinstance(v, float) and not np.isfinite(v))


class _Cells(Formatter):
    """``str.format`` for report cells: None, a missing field or a non-finite number is ``-``;
    the conversion ``!e`` makes an empty text ``-`` too."""

    def get_value(self, key, args, kwargs):
        return kwargs.get(key)

    def get_field(self, field_name, args, kwargs):
        try:
            return super().get_field(field_name, args, kwargs)
        except (KeyError, TypeError):  # an item of a missing row
            return None, field_name

    def convert_field(self, value, conversion):
        if conversion == "e":
            return None if value in ("", None) else value
        return super().convert_field(value, conversion)

    def format_field(self, value, format_spec):
        return "-" if _missing(value) else format(value, format_spec)


_CELLS = _Cells()


def number(v: object, fmt: str = ".1f") -> str:
    """A number as a report's cell: ``format(v, fmt)``, ``-`` for None or not finite."""
    return _CELLS.format_field(v, fmt)


def md_table(header: list[str], rows: Iterable[list[str]]) -> list[str]:
    """A markdown table: the header, the rule, one line per row and a blank line."""
    return ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|",
            *("| " + " | ".join(r) + " |" for r in rows), ""]


def expand_levels(items: Iterable[tuple[str, str]]) -> list[tuple[str, str]]:
    """``(key, value)`` pairs with each run of keys holding ``@`` repeated, together, for every
    rise level, ``@`` the level in key and value."""
    out: list[tuple[str, str]] = []
    run: list[tuple[str, str]] = []
    for key, value in [*items, ("", "")]:
        if "@" in key:
            run.append((key, value))
            continue
        out += [(k.replace("@", str(lvl)), v.replace("@", str(lvl)))
                for lvl in RISE_LEVELS for k, v in run]
        run = []
        if key:
            out.append((key, value))
    return out


def table(name: str, rows: Iterable[Mapping]) -> list[str]:
    """The markdown table ``name`` of report.yaml with a line per row of ``rows``."""
    cols = expand_levels(texts()["tables"][name].items())
    return md_table([h for h, _ in cols], [[_CELLS.vformat(t, (), r) for _, t in cols]
                                           for r in rows])


def section(name: str, rows: Mapping[str, Iterable[Mapping]] | None = None,
            **fields: object) -> list[str]:
    """The markdown lines of section ``name`` of report.yaml: its texts formatted with
    ``fields``, its tables with ``rows[table name]``, each block followed by a blank line."""
    out: list[str] = []
    for block in texts()[name]:
        if isinstance(block, dict):
            out += table(block["table"], (rows or {})[block["table"]])
        else:
            out += [*block.format(**fields).split("\n"), ""]
    return out
