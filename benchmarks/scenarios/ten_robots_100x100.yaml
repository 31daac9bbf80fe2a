# Ten robots on a 100 x 100 grid, deployed from one entry point: all ten start in a
# 4 x 3 block of cells near a corner, so their perception fields overlap heavily at
# first and the fleet has to spread out.  Sensors as in the paper's Table 3 (radius
# 4-6, eta 0.1-0.3).  Used by benchmarks/bench_certified.py for the "10 robots,
# 100 x 100, clustered starts, horizon 6" setting (dumped with --solver local).  With
# --solver paths, give it supervisor.solver_options {gap_tol: 0.01}: at the default
# 1e-6 a call on the ten-robot group runs for minutes, to its work budgets.
name: ten-robots-100x100
seed: 0
steps: 120
grid: {width: 100, height: 100}
obstacles:
  random_count: 800
  rectangles: [[30, 20, 31, 60], [60, 45, 90, 46]]
initial_certainty: {default: 0.0}
victims:
  stay_probability: 0.6
  health_model: {alpha: 0.25, beta: 0.0166666667, gamma: 1.0, critical: 30}
  random_count: 60
  random_health: [20, 100]
robots:
  - {start: [10, 10], perception_radius: 6, eta: 0.1}
  - {start: [11, 10], perception_radius: 4, eta: 0.3}
  - {start: [12, 10], perception_radius: 5, eta: 0.2}
  - {start: [13, 10], perception_radius: 6, eta: 0.1}
  - {start: [10, 11], perception_radius: 4, eta: 0.3}
  - {start: [11, 11], perception_radius: 5, eta: 0.2}
  - {start: [12, 11], perception_radius: 6, eta: 0.1}
  - {start: [13, 11], perception_radius: 4, eta: 0.3}
  - {start: [10, 12], perception_radius: 5, eta: 0.2}
  - {start: [11, 12], perception_radius: 6, eta: 0.1}
controller: cooperative
solver: local
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6}
