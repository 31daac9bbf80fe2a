# Three robots on the general case's map (section 4.1 of the paper): the paper's two
# robots of Table 3 plus a third between them, so that three-robot search conflicts
# (card(E_i & E_j) > tau_int for several pairs at once) are frequent.  Used by
# benchmarks/bench_certified.py for the "3 robots, horizon 6" setting.
name: three-robots
seed: 0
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
  - {start: [0, 15], perception_radius: 6, eta: 0.1}
  - {start: [12, 24], perception_radius: 4, eta: 0.3}
  - {start: [6, 20], perception_radius: 5, eta: 0.2}
controller: cooperative
solver: local
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05, horizon: 6}
