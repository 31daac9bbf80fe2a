# Held out: benchmarks/bench_teams.py reports it apart from the scenarios the method
# was developed on, and nothing in saropt was tuned on it.
# Twenty robots, 150 x 150, two clusters of ten (5 x 2 blocks) a quarter of the grid apart.
name: twenty-robots-unseen
seed: 23
steps: 100
grid: {width: 150, height: 150}
obstacles:
  random_count: 1500
initial_certainty: {default: 0.05}
victims:
  stay_probability: 0.6
  health_model: {alpha: 0.25, beta: 0.0166666667, gamma: 1.0, critical: 30}
  random_count: 100
  random_health: [20, 100]
robots:
  - {start: [30, 40], perception_radius: 5, eta: 0.2}
  - {start: [31, 40], perception_radius: 6, eta: 0.1}
  - {start: [32, 40], perception_radius: 4, eta: 0.3}
  - {start: [33, 40], perception_radius: 6, eta: 0.2}
  - {start: [34, 40], perception_radius: 5, eta: 0.2}
  - {start: [30, 41], perception_radius: 6, eta: 0.1}
  - {start: [31, 41], perception_radius: 4, eta: 0.3}
  - {start: [32, 41], perception_radius: 6, eta: 0.2}
  - {start: [33, 41], perception_radius: 5, eta: 0.2}
  - {start: [34, 41], perception_radius: 6, eta: 0.1}
  - {start: [80, 100], perception_radius: 4, eta: 0.3}
  - {start: [81, 100], perception_radius: 6, eta: 0.2}
  - {start: [82, 100], perception_radius: 5, eta: 0.2}
  - {start: [83, 100], perception_radius: 6, eta: 0.1}
  - {start: [84, 100], perception_radius: 4, eta: 0.3}
  - {start: [80, 101], perception_radius: 6, eta: 0.2}
  - {start: [81, 101], perception_radius: 5, eta: 0.2}
  - {start: [82, 101], perception_radius: 6, eta: 0.1}
  - {start: [83, 101], perception_radius: 4, eta: 0.3}
  - {start: [84, 101], perception_radius: 6, eta: 0.2}
controller: cooperative
solver: local
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6}
