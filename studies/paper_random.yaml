# The paper's general case (section 4.1-4.2): 20 seeded scenarios of 300 steps on the
# built-in default scenario (saropt/data/default.yaml: 40 x 25 grid, 25 victims, about
# 10 % random obstacles, the two robots of Table 3, Table 1's parameters), every
# controller of the comparison.  The seed places the obstacles and victims and drives
# the victims' walk, so seeds 1..20 are the paper's "20 seeded scenarios".
#
#   saropt study studies/paper_random.yaml --jobs 4          # the whole study
#   saropt study studies/paper_random.yaml --seeds 2 --steps 30 --jobs 2   # a smoke test
#   saropt report saropt-out/paper-random
#
# The supervisor's solver is the base scenario's (milp, HiGHS) with its 1 s budget;
# selfish, ACS and exhaustive do not call a solver and run once per seed.
name: paper-random
description: "Section 4.1-4.2: 20 seeded random scenarios, 300 steps, five controllers"
base: default
seeds: {start: 1, count: 20}
steps: 300
controllers: [cooperative, selfish, pure_mpc, acs, exhaustive]
