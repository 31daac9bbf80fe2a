# The reproduction's own finding and the variants that explain it.
#
# Finding (studies/results/paper_random, saropt profile, 20 seeds): with an exact
# supervisor (`paths`, the certified optimum), pure MPC reaches every certainty level
# earlier than the cooperative controller and ends higher.  Two explanations, each a
# variant changed alone from `baseline` (the general case, saropt profile):
#   pure-pattern    pure MPC with the paper profile's pattern search (600 evaluations, no
#                   restarts): does pure MPC's lead come from the exact solver?      P
#   coop-each-step  the cooperative controller with its supervisor called at every step,
#                   conflict or not (supervisor.call_on: always), warm-started by the local
#                   paths: pure MPC's call frequency.  Does cooperative close the gap when
#                   its supervisor acts as often as pure MPC's?                          C
#   coop-every-3    the same, called at every third step (call_every: 3): between the two,
#                   a dose-response of the call frequency.                               C
# The option calls "every k-th step regardless of conflicts" rather than "at conflict steps
# at most every k steps": the second only removes calls, and the finding asks whether more
# calls (pure MPC's) explain pure MPC's lead.
# All borrow the other controllers' runs from `baseline`.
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
  - name: coop-each-step
    overrides: {supervisor: {call_on: always}}
    controllers: [cooperative]
    borrow: baseline
  - name: coop-every-3
    overrides: {supervisor: {call_on: always, call_every: 3}}
    controllers: [cooperative]
    borrow: baseline
