# The paper's general case (section 4.1, Tables 1 and 3), 0-based cells.
name: general-case
seed: 1                      # a seed whose run meets search conflicts, so the supervisor is called
steps: 300
grid: {width: 40, height: 25}
obstacles:
  random_count: 100          # about 10 % of the cells, seeded, every free cell stays reachable
initial_certainty: {default: 0.0}
victims:
  stay_probability: 0.6
  health_model: {alpha: 0.25, beta: 0.0166666667, gamma: 1.0, critical: 30}
  random_count: 25
  random_health: [20, 100]
robots:                      # Table 3 "General case": (1,16) and (13,25), 1-based
  - {start: [0, 15], perception_radius: 6, eta: 0.1}
  - {start: [12, 24], perception_radius: 4, eta: 0.3}
controller: cooperative
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05}
# The solver, its budget, the local planner and the e_v terms come from the profile
# (saropt by default: the best backend on its default work budget, branch-and-bound,
# compressed e_v scale);
# `profile: paper` selects the paper's choices (docs/profiles.md).
