# The paper's general case (section 4.1-4.2): 20 seeded scenarios of 300 steps on the
# built-in default scenario (saropt/data/default.yaml: 40 x 25 grid, 25 victims, about
# 10 % random obstacles, the two robots of Table 3, Table 1's parameters), every
# controller of the comparison, under both profiles (docs/profiles.md).  The seed
# places the obstacles and victims and drives the victims' walk, so seeds 1..20 are
# the paper's "20 seeded scenarios", and two controllers on one seed see one world.
#
#   saropt study studies/paper_random.yaml --jobs 2          # the whole study
#   saropt study studies/paper_random.yaml --seeds 2 --steps 30 --jobs 2   # a smoke test
#   saropt report saropt-out/paper-random
#
# Scenarios:
#   general-case        profile saropt (paths supervisor on its default work budget, exact
#                       branch-and-bound local planner)
#   general-case-paper  profile paper (A* + Yen, linear e_v terms, pattern search with a
#                       deterministic evaluation budget)
#   *-faults            the cooperative controller with half of its supervisor calls
#                       failing (injected errors, seeded): robustness to a failing
#                       supervisor, judged against the scenario without the faults.
#                       (A supervisor down for the whole run is exactly the selfish
#                       controller, which the other claims cover.)
# Selfish, ACS and exhaustive do not call a solver and run once per seed.
name: paper-random
description: "Section 4.1-4.2: 20 seeded random scenarios, 300 steps, five controllers, both profiles"
base: default
scenarios:
  - {name: general-case}
  - {name: general-case-paper, overrides: {profile: paper}}
  - name: general-case-faults
    overrides: {faults: {solver_error_rate: 0.5}}
    controllers: [cooperative]
  - name: general-case-paper-faults
    overrides: {profile: paper, faults: {solver_error_rate: 0.5}}
    controllers: [cooperative]
seeds: {start: 1, count: 20}
steps: 300
controllers: [cooperative, selfish, pure_mpc, acs, exhaustive]
