# Solver comparison inside the simulator: the cooperative controller (local fuzzy
# controllers + supervisory MPC) with every supervisor backend, on the same seeds of
# the general case, plus problems dumped for an offline comparison.
#
#   saropt study studies/solvers.yaml --jobs 4
#   saropt report saropt-out/solver-comparison
#   saropt compare saropt-out/solver-comparison/general-case/cooperative-milp/seed001/problems \
#       --solvers milp,scip,relax,nlp,pattern,search --time-limit 0.1,0.3,1,3
#
# `offline`: the runs with solver `milp` write every supervisor problem they build
# (with its warm start) into `problems/` inside their run folder; study.json lists
# those folders under offline.problem_dirs, with the solvers and time limits below.
# The in-simulation runs all use one budget (time_limit_s), so backends differ only
# in what they find within it.
name: solver-comparison
description: "Cooperative controller with every supervisor backend; offline problem dumps"
base: default
seeds: [1, 2, 3]
steps: 100
controllers: [cooperative]
solvers: [milp, scip, relax, nlp, pattern, search, local]
time_limit_s: 1.0
offline:
  dump_dir: problems
  from_solver: milp
  solvers: [milp, scip, relax, nlp, pattern, search, local]
  time_limits_s: [0.1, 0.3, 1.0, 3.0]
