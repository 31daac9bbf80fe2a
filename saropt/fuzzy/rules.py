"""The rule base of the local fuzzy controller: Table 2 of the paper, verbatim.

Each rule reads "if e_v is A1 and h_v is A2 and c is A3 then rho is B" and is stored
as the tuple ``(A1, A2, A3, B)``; ``RULES[0]`` is the paper's rule R_1.  The
paper's "Partially Known" / "Partial" certainty is the term ``"partial"``.
"""

from __future__ import annotations

from saropt.errors import InternalError
from saropt.world.fuzzy_terms import C_TERMS, E_V_TERMS, H_V_TERMS, RHO_TERMS, TERMS

__all__ = [
    "C_TERMS",
    "E_V_TERMS",
    "H_V_TERMS",
    "RHO_TERMS",
    "RULES",
    "TERMS",
    "rule_table",
]

RULES: tuple[tuple[str, str, str, str], ...] = (
    ("low", "stable", "known", "very_low"),  # R1
    ("low", "medium", "known", "very_low"),  # R2
    ("low", "stable", "partial", "very_low"),  # R3
    ("low", "medium", "partial", "low"),  # R4
    ("low", "critical", "known", "low"),  # R5
    ("medium", "medium", "partial", "low"),  # R6
    ("medium", "critical", "known", "low"),  # R7
    ("low", "stable", "unknown", "low"),  # R8
    ("medium", "stable", "known", "medium"),  # R9
    ("medium", "medium", "known", "medium"),  # R10
    ("medium", "stable", "partial", "medium"),  # R11
    ("high", "stable", "partial", "medium"),  # R12
    ("high", "medium", "known", "medium"),  # R13
    ("high", "critical", "known", "medium"),  # R14
    ("low", "critical", "partial", "medium"),  # R15
    ("low", "medium", "unknown", "medium"),  # R16
    ("high", "stable", "known", "high"),  # R17
    ("medium", "stable", "unknown", "high"),  # R18
    ("medium", "medium", "unknown", "high"),  # R19
    ("high", "stable", "unknown", "high"),  # R20
    ("low", "critical", "unknown", "high"),  # R21
    ("medium", "critical", "partial", "very_high"),  # R22
    ("high", "medium", "partial", "very_high"),  # R23
    ("medium", "critical", "unknown", "very_high"),  # R24
    ("high", "medium", "unknown", "very_high"),  # R25
    ("high", "critical", "partial", "very_high"),  # R26
    ("high", "critical", "unknown", "very_high"),  # R27
)
"""The 27 rules of Table 2 as ``(e_v, h_v, c, rho)`` term tuples, rule R_1 first."""


def rule_table() -> dict[tuple[str, str, str], str]:
    """The rule base as a dict ``(e_v term, h_v term, c term) -> rho term``."""
    table = {(e, h, c): rho for e, h, c, rho in RULES}
    if len(table) != len(RULES):  # pragma: no cover - guarded by the tests
        raise InternalError("duplicate antecedent in RULES")
    return table
