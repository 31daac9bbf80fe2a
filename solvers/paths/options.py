"""Options of the ``paths`` backend: one work budget shared out between the stages, and the rest.

``work`` (W) is the backend's work budget in work units (prefixes, pairs, response
bounds, branch-and-bound nodes).  The share rule gives every stage a fixed part of
W for each time it runs:

=========================================  ==========  ==========================
stage (per run)                            share of W  unit
=========================================  ==========  ==========================
one robot's enumeration                    W / 5       prefixes generated
one two-robot group's pair search          W           pairs evaluated
one group's star relaxation (3+ robots)    W / 5       pairs evaluated
one group's response bounds                W / 100     (column, other robot) bounds
one group's master program (3+ robots)     W / 500     branch-and-bound nodes
one pricing search (branch-and-price)      W / 50      labels generated
one pair move of its neighbourhood search  W / 20      work units of that solve
one branch and bound's LPs (4+ robots)     W / 10      LP work (simplex iterations
                                                       times nonzeros / 1000)
=========================================  ==========  ==========================

With the default W = 10^8 these are 2*10^7 prefixes, 10^8 pairs, 2*10^7 pairs,
10^6 response bounds, 2*10^5 nodes and 10^7 LP work units.  A stage's budget given in
``advanced`` (``max_prefixes``, ``max_pairs``, ``max_response_pairs``,
``max_response_bounds``, ``max_master_nodes``, ``team_lp_work``) replaces its share.  The
best-response heuristic's enumerations (the 8 best paths of a robot on the map the others
leave) count their prefixes as work but have no budget of their own.  The other settings
in ``advanced`` are counts that shape the search rather than budget it (pool size, cut
rounds, the largest master, when the dual stage runs, the master's solver).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field
from saropt.solvers.base import SolverOptions

__all__ = ["PRESETS", "PathsAdvanced", "PathsOptions", "StageBudgets"]

DEFAULT_WORK = 100_000_000


class PathsAdvanced(BaseModel):
    """Settings of the ``paths`` search beyond the work budget (defaults suit most problems)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    pool: int = Field(16, ge=1, description="Paths per robot kept by the first enumeration "
                      "(the pool the incumbent heuristics combine).")
    max_prefixes: int | None = Field(None, ge=1, description="Prefixes one robot's "
                                     "enumeration may generate (None: W / 5).")
    max_pairs: int | None = Field(None, ge=1, description="Pairs one two-robot pair search "
                                  "may evaluate (None: W).")
    max_response_pairs: int | None = Field(None, ge=1, description="Pairs the star "
                                           "relaxation of one group of three or more robots "
                                           "may evaluate (None: W / 5).")
    max_response_bounds: int | None = Field(None, ge=0, description="Response bounds of one "
                                            "group's fixing test, in (column, other robot) "
                                            "bounds; past it a column counts the other robot's "
                                            "best stand-alone value instead (None: W / 100).")
    max_master_nodes: int | None = Field(None, ge=1, description="Branch-and-bound nodes of "
                                         "one group's master program, over all its cut rounds "
                                         "(None: W / 500).")
    max_rounds: int = Field(50, ge=1, description="Cut rounds (master solves) of one group's "
                            "master program.")
    max_master_columns: int = Field(20_000, ge=1, description="The largest master program "
                                    "built, in columns; a group with more columns left after "
                                    "fixing keeps the fixing bound, unproven.")
    dual_above: int = Field(20_000, ge=0, description="A group of three or more robots with "
                            "more columns than this left after the fixing test is first "
                            "bounded by column generation.")
    max_dual_rounds: int = Field(20, ge=0, description="LPs of that column generation "
                                 "(0: the dual stage never runs).")
    dual_columns: int = Field(50, ge=1, description="Columns priced into the column "
                              "generation's LP per robot and round.")
    master: Literal["highs", "scip"] = Field("highs", description="The master program's "
                                             "solver: HiGHS, or SCIP as a cross-check.")
    teams_from: int = Field(4, ge=2, description="Groups of this many robots or more are "
                            "solved by branch-and-price (columns priced on the dual-adjusted "
                            "maps, no enumeration up front); smaller groups by the stages "
                            "above. A number above the fleet switches it off.")
    team_rounds: int = Field(30, ge=1, description="LPs of one branch-and-price group's "
                             "column generation.")
    team_columns: int = Field(20, ge=1, description="Columns priced into that LP per robot "
                              "and round.")
    team_columns_per_robot: int = Field(1_000, ge=1, description="Columns per robot the "
                                        "reduced-cost enumeration may leave for the branch and "
                                        "bound over them (more: the group goes to the "
                                        "branch-and-price tree, team_price_nodes).")
    team_nodes: int = Field(200, ge=1, description="Branch-and-bound nodes of one "
                            "branch-and-price group.")
    team_lp_work: int | None = Field(None, ge=1, description="Simplex work of the LPs of "
                                     "that branch and bound, in LP work units (simplex "
                                     "iterations times the LP's nonzeros / 1000; None: "
                                     "W / 10).")
    team_price_nodes: int = Field(0, ge=0, description="Nodes of the branch-and-price "
                                  "tree (column generation at every node, priced under its "
                                  "robot-cell decisions) of a group whose reduced-cost "
                                  "enumeration exceeds team_columns_per_robot; 0: such a "
                                  "group keeps its Lagrangian bound, unproven.")
    team_node_rounds: int = Field(10, ge=1, description="LPs of one branch-and-price node "
                                  "before it branches (a node whose LP choice is integral "
                                  "prices on, up to five times as many).")
    team_tailing: float = Field(1e-3, ge=0.0, description="A branch-and-price node branches "
                                "once two LP rounds lowered its bound by less than this "
                                "(relative).")
    team_lns: int | None = Field(None, ge=0, description="Moves (exact re-optimisations of "
                                 "team_lns_size robots, the others fixed) of the "
                                 "neighbourhood search of one branch-and-price group (None: "
                                 "as many as it has robots).")
    team_lns_size: Literal[2, 3] = Field(2, description="Robots one move of that "
                                         "neighbourhood search re-optimises together.")
    team_lns_work: int | None = Field(None, ge=1, description="Work of one group's whole "
                                      "neighbourhood search (None: W / 20 times the group's "
                                      "robots); each move may use W / 20.")
    best_responses: bool = Field(True, description="Run the best-response heuristic (best "
                                 "paths of one robot on the map the others leave, every "
                                 "robot in turn) on the incumbent of a group of two or more "
                                 "robots.")
    team_memory: bool = Field(True, description="Start a call from the previous call's paths "
                              "shifted by the steps between them and its multipliers (one "
                              "solver instance, a later step).")


class PathsOptions(SolverOptions):
    """Options of the ``paths`` backend (see :mod:`saropt.solvers.paths.options` for the share
    rule); ``gap_tol``, ``time_limit_s``, ``threads`` and ``seed`` as every backend has them
    (``seed`` and ``threads`` go to the master's solver; BLAS runs on ``threads`` too)."""

    work: int = Field(DEFAULT_WORK, ge=1, description="Work budget W in work units, shared "
                      "out between the stages by the share rule.")
    advanced: PathsAdvanced = Field(default_factory=PathsAdvanced,
                                    description="Settings beyond the work budget.")

    def stage_budgets(self) -> StageBudgets:
        """Every stage's budget: its share of ``work`` unless ``advanced`` gives it."""
        adv, w = self.advanced, self.work

        def pick(given: int | None, share: int) -> int:
            return share if given is None else given

        return StageBudgets(prefixes=pick(adv.max_prefixes, w // 5),
                            pairs=pick(adv.max_pairs, w),
                            response_pairs=pick(adv.max_response_pairs, w // 5),
                            response_bounds=pick(adv.max_response_bounds, w // 100),
                            master_nodes=pick(adv.max_master_nodes, w // 500))


@dataclass(frozen=True)
class StageBudgets:
    """The work budget of each stage, per run of the stage (see the module docstring)."""

    prefixes: int
    pairs: int
    response_pairs: int
    response_bounds: int
    master_nodes: int


#: The budget presets: ``small`` and ``large`` scale W and keep their own stage budgets.
PRESETS: dict[str, dict] = {
    "small": {"work": 2_000_000,
              "advanced": {"team_rounds": 10, "team_nodes": 20, "team_columns_per_robot": 300,
                           "team_price_nodes": 0, "team_lp_work": 2_000_000,
                           "max_prefixes": 2_000_000, "max_response_pairs": 1_000_000,
                           "max_response_bounds": 500_000, "max_master_nodes": 20_000,
                           "max_rounds": 10, "max_master_columns": 5_000, "dual_above": 5_000,
                           "max_dual_rounds": 5}},
    "default": {},
    "large": {"work": 1_000_000_000,
              "advanced": {"team_rounds": 60, "team_nodes": 2_000, "team_columns_per_robot": 5_000,
                           "team_price_nodes": 500,
                           "max_response_bounds": 20_000_000, "max_rounds": 200,
                           "dual_above": 100_000, "max_dual_rounds": 60,
                           "max_master_columns": 100_000}},
}
