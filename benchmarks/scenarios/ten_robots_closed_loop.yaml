# Ten robots on a 100 x 100 grid, clustered start, the cooperative controller with the
# supervisor solved by "paths" at a 1 % gap: the closed-loop benchmark of
# benchmarks/bench_teams.py ("closed loop: 10 robots, 100 x 100, cooperative, 100 steps").
name: ten-robots-closed-loop
seed: 3
steps: 100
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
  - {start: [20, 60], perception_radius: 6, eta: 0.1}
  - {start: [21, 60], perception_radius: 4, eta: 0.3}
  - {start: [22, 60], perception_radius: 5, eta: 0.2}
  - {start: [23, 60], perception_radius: 6, eta: 0.1}
  - {start: [20, 61], perception_radius: 4, eta: 0.3}
  - {start: [21, 61], perception_radius: 5, eta: 0.2}
  - {start: [22, 61], perception_radius: 6, eta: 0.1}
  - {start: [23, 61], perception_radius: 4, eta: 0.3}
  - {start: [20, 62], perception_radius: 5, eta: 0.2}
  - {start: [21, 62], perception_radius: 6, eta: 0.1}
controller: cooperative
solver: paths
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6, solver_options: {gap_tol: 0.01}}
