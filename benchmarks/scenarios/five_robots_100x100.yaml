# Five robots on a 100 x 100 grid, deployed together: a 3 + 2 block of adjacent cells,
# so their perception fields overlap and all five usually form one interaction group.
# Sensors as in the paper's Table 3 (radius 4-6, eta 0.1-0.3).  Used by
# benchmarks/bench_teams.py for the "5 robots, 100 x 100, clustered starts, horizon 6"
# setting (problems dumped with --solver local).
name: five-robots-100x100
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
  - {start: [40, 40], perception_radius: 6, eta: 0.1}
  - {start: [41, 40], perception_radius: 4, eta: 0.3}
  - {start: [42, 40], perception_radius: 5, eta: 0.2}
  - {start: [40, 41], perception_radius: 6, eta: 0.1}
  - {start: [41, 41], perception_radius: 4, eta: 0.3}
controller: cooperative
solver: local
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6}
