# Held out: benchmarks/bench_teams.py reports it apart from the scenarios the method
# was developed on, and nothing in saropt was tuned on it.
# Five robots, 100 x 100, a 3 x 2 block two cells apart (one corner empty), initial certainty 0.1.
name: five-robots-unseen
seed: 11
steps: 120
grid: {width: 100, height: 100}
obstacles:
  random_count: 600
initial_certainty: {default: 0.1}
victims:
  stay_probability: 0.6
  health_model: {alpha: 0.25, beta: 0.0166666667, gamma: 1.0, critical: 30}
  random_count: 40
  random_health: [20, 100]
robots:
  - {start: [60, 30], perception_radius: 5, eta: 0.2}
  - {start: [62, 30], perception_radius: 6, eta: 0.1}
  - {start: [64, 30], perception_radius: 4, eta: 0.3}
  - {start: [60, 32], perception_radius: 6, eta: 0.2}
  - {start: [62, 32], perception_radius: 5, eta: 0.2}
controller: cooperative
solver: local
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6}
