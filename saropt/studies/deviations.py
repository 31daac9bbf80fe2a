"""Where the implementation departs from the paper's text: the Deviations section of a report
and the table of docs/deviations.md, both rendered from ``claims/deviations.yaml``.

Each :class:`Deviation` names what the paper says, what each profile does, why, and the
variant of ``studies/sensitivity.yaml`` that measures its effect.  docs/deviations.md
adds the points where the paper is silent or ambiguous; its table of deviations is
:func:`docs_table` (``python -m saropt.studies.deviations docs/deviations.md`` rewrites
it, a test keeps it current).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from saropt.studies.markdown import md_table, package_yaml, section
from saropt.world.profiles import PAPER_MAX_EVALUATIONS

__all__ = ["DEVIATIONS", "Deviation", "deviations_markdown", "docs_table"]

BEGIN = "<!-- deviations table: generated from saropt/studies/claims/deviations.yaml -->"
END = "<!-- end of the generated table -->"


@dataclass(frozen=True)
class Deviation:
    """One departure from the text: ``paper`` says, ``saropt`` / ``paper_profile`` do, ``reason``."""

    key: str
    topic: str
    paper: str
    saropt: str
    paper_profile: str
    reason: str
    variant: str = ""


def _load() -> tuple[Deviation, ...]:
    fill = {"max_evaluations": PAPER_MAX_EVALUATIONS}
    return tuple(Deviation(**{k: str(v).format(**fill) for k, v in e.items()})
                 for e in package_yaml("claims/deviations.yaml")["deviations"])


DEVIATIONS: tuple[Deviation, ...] = _load()
"""The deviations, in the order of claims/deviations.yaml."""


def _table(profiles: list[str]) -> list[str]:
    head = ["topic", "paper", *(f"here ({p} profile)" for p in profiles), "why", "sensitivity variant"]
    return md_table(head, [[d.topic, d.paper, *(d.paper_profile if p == "paper" else d.saropt
                                                  for p in profiles), d.reason,
                            f"`{d.variant}`" if d.variant else "-"] for d in DEVIATIONS])


def deviations_markdown(profiles: list[str]) -> list[str]:
    """The Deviations section of a report whose runs used ``profiles``."""
    return section("deviations") + _table(profiles)


def docs_table() -> str:
    """The table of docs/deviations.md, between its markers."""
    return "\n".join([BEGIN, *_table(["saropt", "paper"])[:-1], END])


def _rewrite(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    start, end = text.index(BEGIN), text.index(END) + len(END)
    path.write_text(text[:start] + docs_table() + text[end:], encoding="utf-8")


if __name__ == "__main__":
    _rewrite(Path(sys.argv[1]))
