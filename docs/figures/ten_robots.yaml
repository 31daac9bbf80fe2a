# Ten selfish robots with mixed sensors on the general case's world (40 x 25 cells, 100 random
# obstacles, 25 moving victims): the scenario of docs/figures/ten_robots_paths.png.
# Redraw the figure with (README, "Figures"):
#   saropt solve docs/figures/ten_robots.yaml --out saropt-out/ten-robots --force
#   cp saropt-out/ten-robots/paths.png docs/figures/ten_robots_paths.png
name: ten-robots
seed: 0
steps: 150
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
  - {start: [2, 2], perception_radius: 3, eta: 0.2}
  - {start: [20, 0], perception_radius: 5, eta: 0.15}
  - {start: [38, 2], perception_radius: 4, eta: 0.25}
  - {start: [38, 22], perception_radius: 3, eta: 0.1}
  - {start: [26, 24], perception_radius: 5, eta: 0.3}
  - {start: [20, 12], perception_radius: 4, eta: 0.2}
  - {start: [10, 8], perception_radius: 3, eta: 0.15}
  - {start: [30, 12], perception_radius: 6, eta: 0.25}
controller: selfish            # fast to redraw; `--controller cooperative` adds the supervisor
planner: {lambda: 0.6, c1: 2.0, c2: 5.0}
supervisor: {tau_int: 30, w1: 1.0, w2: 0.05}
