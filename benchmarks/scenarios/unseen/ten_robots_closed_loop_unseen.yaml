# Held out: benchmarks/bench_teams.py reports it apart from the scenarios the method
# was developed on, and nothing in saropt was tuned on it.
# Ten robots, 100 x 100, closed loop: a 5 x 2 block of adjacent cells, paths at a 1 % gap.
name: ten-robots-closed-loop-unseen
seed: 29
steps: 100
grid: {width: 100, height: 100}
obstacles:
  random_count: 700
initial_certainty: {default: 0.05}
victims:
  stay_probability: 0.6
  health_model: {alpha: 0.25, beta: 0.0166666667, gamma: 1.0, critical: 30}
  random_count: 50
  random_health: [20, 100]
robots:
  - {start: [70, 20], perception_radius: 5, eta: 0.2}
  - {start: [71, 20], perception_radius: 6, eta: 0.1}
  - {start: [72, 20], perception_radius: 4, eta: 0.3}
  - {start: [73, 20], perception_radius: 6, eta: 0.2}
  - {start: [74, 20], perception_radius: 5, eta: 0.2}
  - {start: [70, 21], perception_radius: 6, eta: 0.1}
  - {start: [71, 21], perception_radius: 4, eta: 0.3}
  - {start: [72, 21], perception_radius: 6, eta: 0.2}
  - {start: [73, 21], perception_radius: 5, eta: 0.2}
  - {start: [74, 21], perception_radius: 6, eta: 0.1}
controller: cooperative
solver: paths
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6, solver_options: {gap_tol: 0.01}}
