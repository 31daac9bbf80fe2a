"""What the relaxation backends ("relax", "nlp") share: their settings and the rounding step.

Both solve :class:`~saropt.formulations.relaxation.ConvexRelaxation` of the
time-expanded model with a library and round the fractional point with
:func:`~saropt.formulations.rounding.round_solution` (the warm start among the
rounding candidates, so it is shortened to its best prefix too).  A bound is the
relaxation's optimum plus the model's truncation error and a solver tolerance,
and exists only when the library reports the relaxation solved.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, Field
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.relaxation import ConvexRelaxation
from saropt.formulations.rounding import round_solution
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.solvers.base import Paths, SearchContext

__all__ = ["RelaxationParameters", "build_relaxation", "rounded_candidates"]

Rounding = Literal["argmax", "visits", "random", "greedy"]


class RelaxationParameters(BaseModel):
    """Settings of the relaxation backends (an options field group; the strengthenings are
    those of :mod:`saropt.formulations.relaxation`, the roundings those of
    :mod:`saropt.formulations.rounding`)."""

    flow: bool = Field(True, description="Add the arc-flow variables and their conservation rows.")
    secant: bool = Field(True, description="Add the secant rows (Weierstrass' product "
                         "inequality) on each cell's certainty.")
    chain: bool = Field(False, description="Add the chain rows (needs flow and secant).")
    chain_cutoff: float = Field(1e-2, ge=0.0, description="Coefficients of the chain rows "
                                "below this are dropped (the rows stay valid).")
    roundings: tuple[Rounding, ...] = Field(("argmax", "visits", "random", "greedy"), min_length=1,
                                            description="Rounding methods tried on the relaxed "
                                            "point; the best rounded paths are kept.")
    samples: int = Field(8, ge=0, le=10_000, description="Draws of the random rounding "
                         "(seeded by seed).")
    tol: float = Field(1e-7, gt=0.0, lt=1.0, description="The library's gap and feasibility "
                       "tolerances.")
    verbose: bool = Field(False, description="The library's log on stdout.")


def build_relaxation(problem: SupervisorProblem, params: RelaxationParameters
                     ) -> tuple[TimeExpandedModel, ConvexRelaxation]:
    """The time-expanded model of ``problem`` and its relaxation with the chosen strengthenings."""
    model = TimeExpandedModel(problem)
    return model, ConvexRelaxation(model, params.flow, params.secant, params.chain,
                                   params.chain_cutoff)


def rounded_candidates(problem: SupervisorProblem, model: TimeExpandedModel, y: np.ndarray | None,
                       ctx: SearchContext, extra: list[Paths] = ()) -> tuple[list[Paths], dict]:
    """The best rounding of ``y`` (the warm start and ``extra`` among the candidates) and the
    best J per rounding method; no candidates without a relaxed point."""
    if y is None:
        ctx.note("no relaxed solution")
        return [], {}
    opt = ctx.options
    paths, _, info = round_solution(problem, model, y, opt.roundings, opt.samples, opt.seed,
                                    extra=[ctx.warm, *extra])
    return [tuple(paths)], {"roundings": info}
