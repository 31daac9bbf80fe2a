# The reproduction's own finding and the variants that explain it.
#
# Finding (studies/results/paper_random, saropt profile, 20 seeds): with an exact
# supervisor (`paths`, the certified optimum), pure MPC reaches every certainty level
# earlier than the cooperative controller and ends higher.  Two explanations, each a
# variant changed alone from `baseline` (the general case, saropt profile):
#   pure-pattern    pure MPC with the paper profile's pattern search (600 evaluations, no
#                   restarts): does pure MPC's lead come from the exact solver?      P
#   coop-always     the supervisor called whenever two perception fields overlap at all
#                   (tau_int 0) instead of above 30 shared cells: does cooperative close
#                   the gap when its supervisor acts (almost) every step as pure MPC's? C
# Both borrow the other controllers' runs from `baseline`.
#
#   saropt study studies/finding.yaml --jobs 2 --resume
#   saropt report saropt-out/finding
name: finding
description: "Pure MPC against cooperative with an exact supervisor, and the variants that explain the gap (general case, saropt profile, 20 seeds)"
base: default
controllers: [cooperative, selfish, pure_mpc]
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
steps: 300
scenarios:
  - {name: baseline}
  - name: pure-pattern
    overrides:
      solver: pattern
      supervisor:
        solver_options: {restarts: false, initial_step: 1.0, min_step: 1.0e-6, max_step: 1000.0,
                         expand: 2.0, contract: 0.5, max_evaluations: 600}
    controllers: [pure_mpc]
    borrow: baseline
  - name: coop-always
    overrides: {supervisor: {tau_int: 0}}
    controllers: [cooperative]
    borrow: baseline
