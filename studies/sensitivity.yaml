# Sensitivity of the paper's conclusions to this reproduction's choices (docs/deviations.md):
# the general case of paper_random.yaml under the saropt profile (`baseline`), and each
# choice changed alone, 20 seeds of 300 steps.  The report's "Claims across scenarios"
# says, per change, which of the paper's conclusions survive it.
#
#   saropt study studies/sensitivity.yaml --jobs 2
#   saropt report saropt-out/sensitivity
#
# A variant runs only the controllers its change touches and borrows the others' runs
# from `baseline` (same seeds, same worlds, unchanged by the change):
#   ev-linear           e_v terms linear over [0, 1] (the paper profile's)      C S P
#   rho-unit            priorities on [0, 1]: c2 = 5/100 is exactly that, since the
#                       fuzzy output scales with its universe and J's grade term is
#                       normalised by c2 * rho_max                               C S P
#   planner-yen         the paper's A* + Yen local planner                       C S
#   supervisor-pattern  pattern search (the paper profile's backend and budget)  C P
#   budget-small        the default backend on its small work-budget preset      C P
#   tau-int-15          conflict threshold tau_int 15 instead of 30               C
#   obstacles-50        50 random obstacles instead of 100 (a new world)          all
#   horizon-4           supervisor horizon 4 moves instead of 6                   C P
name: sensitivity
description: "Each deviation and free parameter varied alone (general case, saropt profile, 20 seeds)"
base: default
scenarios:
  - {name: baseline}
  - name: ev-linear
    overrides:
      fuzzy:
        e_v: {low: [0.0, 0.0, 0.2, 0.45], medium: [0.2, 0.45, 0.55, 0.8], high: [0.55, 0.8, 1.0, 1.0]}
    controllers: [cooperative, selfish, pure_mpc]
    borrow: baseline
  - name: rho-unit
    overrides: {planner: {c2: 0.05}}
    controllers: [cooperative, selfish, pure_mpc]
    borrow: baseline
  - name: planner-yen
    overrides: {planner: {method: yen}}
    controllers: [cooperative, selfish]
    borrow: baseline
  - name: supervisor-pattern
    overrides:
      solver: pattern
      supervisor:
        solver_options: {restarts: false, initial_step: 1.0, min_step: 1.0e-6, max_step: 1000.0,
                         expand: 2.0, contract: 0.5, max_evaluations: 600}
    controllers: [cooperative, pure_mpc]
    borrow: baseline
  - name: budget-small
    overrides: {supervisor: {budget: small}}
    controllers: [cooperative, pure_mpc]
    borrow: baseline
  - name: tau-int-15
    overrides: {supervisor: {tau_int: 15}}
    controllers: [cooperative]
    borrow: baseline
  - name: obstacles-50
    overrides: {obstacles: {random_count: 50}}
  - name: horizon-4
    overrides: {supervisor: {horizon: 4}}
    controllers: [cooperative, pure_mpc]
    borrow: baseline
seeds: {start: 1, count: 20}
steps: 300
controllers: [cooperative, selfish, pure_mpc, acs, exhaustive]
