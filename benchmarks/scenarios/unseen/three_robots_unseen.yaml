# Held out: benchmarks/bench_teams.py reports it apart from the scenarios the method
# was developed on, and nothing in saropt was tuned on it.
# Three robots on a 40 x 25 grid (the general case's size), other seed and sensors.
name: three-robots-unseen
seed: 31
steps: 300
grid: {width: 40, height: 25}
obstacles:
  random_count: 100
initial_certainty: {default: 0.0}
victims:
  stay_probability: 0.6
  health_model: {alpha: 0.25, beta: 0.0166666667, gamma: 1.0, critical: 30}
  random_count: 25
  random_health: [20, 100]
robots:
  - {start: [5, 5], perception_radius: 5, eta: 0.2}
  - {start: [10, 8], perception_radius: 6, eta: 0.1}
  - {start: [3, 12], perception_radius: 4, eta: 0.3}
controller: cooperative
solver: local
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6}
