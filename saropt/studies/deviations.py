"""Where the implementation departs from the paper's text, for the Deviations section of a report.

Each :class:`Deviation` names what the paper says, what each profile does, why,
and the variant of ``studies/sensitivity.yaml`` that measures its effect.
docs/deviations.md holds the full list with the silent and ambiguous points;
this one is the part a report prints (everything that changes results).
"""

from __future__ import annotations

from dataclasses import dataclass

from saropt.world.profiles import PAPER_MAX_EVALUATIONS

__all__ = ["DEVIATIONS", "Deviation", "deviations_markdown"]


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


DEVIATIONS: tuple[Deviation, ...] = (
    Deviation(
        "ev_scale", "e_v membership functions",
        "trapezoids of Fig. 4 (lost), read as spread evenly over [0, 1]",
        "on the compressed scale of (1 - eta) exp(-r): low up to 0.003, medium to 0.015, high above",
        "linear over [0, 1] (low [0, 0, 0.2, 0.45], medium [0.2, 0.45, 0.55, 0.8], high [0.55, 0.8, 1, 1])",
        "(1 - eta) exp(-r) spans three decades over a perception field; on the linear scale every "
        "victim more than two cells away is 'low' and, by Table 2, ranks with an empty unexplored cell",
        "ev-linear"),
    Deviation(
        "rho_scale", "priority scale", "not stated (Fig. 4 lost)", "rho on [0, 100]", "rho on [0, 100]",
        "with rho on [0, 1] and c1 = 2, c2 = 5, lambda = 0.6 no path of three or more cells grades "
        "above its own first move (eq. (10)): the local planner degenerates to a greedy step",
        "rho-unit"),
    Deviation(
        "discount", "exploration discount, eq. (8)", "lambda**k with k the absolute time step",
        "lambda**(k - kappa), counted from the current step", "lambda**(k - kappa)",
        "0.6**k vanishes after a few dozen steps (0.6**300 = 1e-67): every path's exploration degree "
        "would be 0 and every robot would stand still"),
    Deviation(
        "normalise", "normalisation of J, eq. (11)", "Remark 2: the terms are normalised, not how",
        "grade term divided by c2 * rho_max; certainty term = certainty the paths add, in cells",
        "the same", "both terms then count cells and neither swamps the other with w1 = 1, "
        "w2 = 0.05; `supervisor.normalise: false` gives eq. (11) verbatim"),
    Deviation(
        "planner", "local planner", "A* + Yen's k shortest paths to every cell (k not given)",
        "exact branch-and-bound over all simple paths in the perception field (best grade, never "
        "below Yen's)", "Yen's k = 3 shortest simple paths to every cell (unit weights: A* adds nothing)",
        "the exact planner finds the path of highest grade; Yen's candidates are shortest paths and "
        "miss the detours that explore more", "planner-yen"),
    Deviation(
        "obstacles", "random obstacles", "'seeded random placement', count not given",
        "100 random obstacle cells (10 %), placed so that every free cell stays reachable", "the same",
        "a plausible density that keeps the 40 x 25 grid connected", "obstacles-50"),
    Deviation(
        "backend", "supervisor and pure-MPC solver", "MATLAB pattern search, waypoints rounded to cells",
        "paths: the exact path-set formulation, which returns the certified optimum",
        "pattern search with MATLAB's defaults (no restarts, mesh 1 to 1e-6, expansion 2, "
        "contraction 0.5)", "an optimum proven at every call leaves no solver effect in the results",
        "supervisor-pattern"),
    Deviation(
        "budget", "supervisor budget", "'a limited time budget', not stated",
        "the backend's default work-budget preset (deterministic)", f"{PAPER_MAX_EVALUATIONS} pattern-search evaluations per "
        "call (deterministic), calibrated so that pure MPC decides in about 1.9 times the "
        "cooperative controller's time, as Table 5 (8.6 s vs 4.5 s)",
        "a wall-clock budget makes runs depend on the machine; a work budget does not",
        "budget-small"),
    Deviation(
        "horizon", "prediction horizon", "N^p = the longest local path, max_i l(P_i)",
        "a fixed H moves per path, the largest perception radius (6 in the general case)", "the same",
        "a fixed horizon gives the solvers a fixed program size; the local paths are cut or "
        "extended to it for the warm start", "horizon-4"),
    Deviation(
        "corner", "corner cutting", "8 neighbours (Fig. 2a), corners not discussed",
        "a diagonal move between two obstacle cells is allowed (corner cutting)", "the same",
        "the paper's movement model names no exception"),
    Deviation(
        "freeze", "health after detection", "not stated in the text; Table 6 fits only a frozen health",
        "frozen at the first detection (victims.health_freezes_on_detection)", "the same",
        "reconstructing case 5's initial health from Table 6 reproduces all nine values only if "
        "the health stops changing at detection"),
    Deviation(
        "eta", "eta, eq. (3)", "the prose calls eta = 1 perfect; eq. (3) gives "
        "sigma_i = eta_i at the robot's cell, so eta near 0 is accurate", "eq. (3) as written",
        "the same", "the case study (robot 1 with eta 0.1 is the accurate one) follows the equation"),
    Deviation(
        "cases", "the structured cases", "layouts only in the lost figures; victims move with p_s = 0.6",
        "layouts chosen to fit the text (studies/cases/scenarios); single-seed files keep the "
        "victims still, the *_seeds files use p_s = 0.6 over 20 seeds; tau_int 18 in cases 3 and 5",
        "the same", "with one seed a random walk makes the story a matter of luck; a perception "
        "field of radius 3 has 29 cells, so tau_int = 30 could never register a conflict"),
)
"""The deviations a report lists (docs/deviations.md has them with the silent points)."""


def deviations_markdown(profiles: list[str]) -> list[str]:
    """The Deviations section of a report whose runs used ``profiles``."""
    head = ["topic", "paper", *(f"here ({p} profile)" for p in profiles), "why", "sensitivity variant"]
    rows = []
    for d in DEVIATIONS:
        here = [d.paper_profile if p == "paper" else d.saropt for p in profiles]
        rows.append([d.topic, d.paper, *here, d.reason, f"`{d.variant}`" if d.variant else "-"])
    out = ["## Deviations from the paper", "",
           ("Where this model departs from the paper's text, under the profile(s) of these runs "
            "(docs/deviations.md gives every point where the paper is silent or ambiguous and the "
            "reasons in full; `studies/sensitivity.yaml` varies each marked choice alone)."), "",
           "| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]
