# Held out: benchmarks/bench_teams.py reports it apart from the scenarios the method
# was developed on, and nothing in saropt was tuned on it.
# Ten robots, 100 x 100, a 2 x 5 block of adjacent cells mid-grid, 600 obstacles, 40 victims,
# initial certainty 0.05.
name: ten-robots-unseen
seed: 17
steps: 120
grid: {width: 100, height: 100}
obstacles:
  random_count: 600
  rectangles: [[20, 70, 60, 71]]
initial_certainty: {default: 0.05}
victims:
  stay_probability: 0.6
  health_model: {alpha: 0.25, beta: 0.0166666667, gamma: 1.0, critical: 30}
  random_count: 40
  random_health: [20, 100]
robots:
  - {start: [50, 45], perception_radius: 5, eta: 0.2}
  - {start: [51, 45], perception_radius: 6, eta: 0.1}
  - {start: [50, 46], perception_radius: 4, eta: 0.3}
  - {start: [51, 46], perception_radius: 6, eta: 0.2}
  - {start: [50, 47], perception_radius: 5, eta: 0.2}
  - {start: [51, 47], perception_radius: 6, eta: 0.1}
  - {start: [50, 48], perception_radius: 4, eta: 0.3}
  - {start: [51, 48], perception_radius: 6, eta: 0.2}
  - {start: [50, 49], perception_radius: 5, eta: 0.2}
  - {start: [51, 49], perception_radius: 6, eta: 0.1}
controller: cooperative
solver: local
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6}
