# Solver comparison: what a better supervisor buys in the mission.  The cooperative
# controller (local fuzzy controllers + supervisory MPC on search conflicts) with every
# supervisor backend at the three work-budget presets, on the same seeds of the general
# case (the built-in default scenario), plus the offline comparison of every backend at
# every budget on supervisor problems dumped from the runs with `local`.
#
#   saropt study studies/solvers.yaml --jobs 2 --out /tmp/res/solvers
#   saropt report /tmp/res/solvers       # -> report/report.md, "What a better supervisor buys"
#
# Variants differ only in `supervisor.budget`; `local` (no work budget: every preset is
# the same) runs in `default` only, and the report shows those runs in every budget's
# table.  Every backend stops on its deterministic work budget (no wall clock), so the
# results repeat exactly on any machine (the times aside).
#
# `offline`: the `local` runs dump every supervisor problem they build (with its warm
# start) into `problems/` of their run folder (with `local` the robots stay in conflict,
# so there are many); after the runs, `saropt study` solves two problems of each such run
# (its first and last) with every backend at every budget and stores
# offline/compare.csv and offline/compare_summary.csv.
#
# Steps and cost.  The cooperative controller calls the supervisor only on a search
# conflict: over seeds 1-10 (measured with `search`) 17 calls in the first 40 steps, 23
# in 60, 35 in 100, and 4, 6, 7 of the 10 seeds have any (a run without a call is the
# same for every backend).  Smoke run (`--seeds 2 --steps 20 --jobs 2`, without `paths`,
# on the shared 2-core machine at load average 5): 313 s; seed 2's one call cost 355 s
# of run wall time over all backends and budgets (0.2-1.6 s for search, pattern, relax,
# nlp at small/default; 10-14 s for milp and hybrid; 30-45 s for scip; 52-67 s for the
# MILPs at large), seed 1 had none, and the offline problem 238 s of solve wall time
# (118 s CPU), 121 s with 2 jobs.  So 40 steps, 10 seeds: about 17 x 355 s / 2 = 50 min
# of runs and 8 problems x 238 s / 2 = 16 min offline, about 65 min with --jobs 2 under
# that load and about half on an idle machine (CPU time), plus what `paths` costs.
# 60 steps would add about 25 min.
name: solver-comparison
description: "Cooperative controller with every supervisor backend at budgets small, default and large; offline comparison of every backend and budget on the problems of the local runs"
base: default
scenarios:
  - name: small
    overrides: {supervisor: {budget: small}}
    solvers: [paths, milp, hybrid, scip, relax, nlp, pattern, search]
  - name: default
    overrides: {supervisor: {budget: default}}
  - name: large
    overrides: {supervisor: {budget: large}}
    solvers: [paths, milp, hybrid, scip, relax, nlp, pattern, search]
seeds: {start: 1, count: 10}
steps: 40
controllers: [cooperative]
solvers: [paths, milp, hybrid, scip, relax, nlp, pattern, search, local]
plots: false
offline:
  dump_dir: problems
  from_solver: local
  solvers: [paths, milp, hybrid, scip, relax, nlp, pattern, search, local]
  budgets: [small, default, large]
  max_per_run: 2
