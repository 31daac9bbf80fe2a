# Twenty robots on a 150 x 150 grid in two clusters of ten (two 4 x 3 blocks, one near
# each of two opposite corners), so the supervisor sees two ten-robot groups at first.
# Used by benchmarks/bench_teams.py for the "20 robots, 150 x 150, two clusters of ten,
# horizon 6" setting (dumped with --solver local).
name: twenty-robots-150x150
seed: 0
steps: 100
grid: {width: 150, height: 150}
obstacles:
  random_count: 1800
  rectangles: [[70, 30, 71, 120], [20, 75, 60, 76]]
initial_certainty: {default: 0.0}
victims:
  stay_probability: 0.6
  health_model: {alpha: 0.25, beta: 0.0166666667, gamma: 1.0, critical: 30}
  random_count: 120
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
  - {start: [130, 130], perception_radius: 4, eta: 0.3}
  - {start: [131, 130], perception_radius: 5, eta: 0.2}
  - {start: [132, 130], perception_radius: 6, eta: 0.1}
  - {start: [133, 130], perception_radius: 4, eta: 0.3}
  - {start: [130, 131], perception_radius: 5, eta: 0.2}
  - {start: [131, 131], perception_radius: 6, eta: 0.1}
  - {start: [132, 131], perception_radius: 4, eta: 0.3}
  - {start: [133, 131], perception_radius: 5, eta: 0.2}
  - {start: [130, 132], perception_radius: 6, eta: 0.1}
  - {start: [131, 132], perception_radius: 4, eta: 0.3}
controller: cooperative
solver: local
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6}
