# The environment benchmark's large case (benchmarks/bench_env.py): 10 robots with
# different sensors on a 100 x 100 grid; walls with gaps plus random obstacles (seeded).
name: ten-robots-100x100-env
seed: 0
steps: 300
grid: {width: 100, height: 100}
obstacles:
  rectangles:                # four walls, each with a gap
    - [33, 0, 33, 40]
    - [33, 46, 33, 99]
    - [66, 0, 66, 60]
    - [66, 66, 66, 99]
  random_count: 300
initial_certainty: {default: 0.0}
victims:
  stay_probability: 0.6
  random_count: 100
  random_health: [20, 100]
robots:
  - {start: [5, 5], perception_radius: 6, eta: 0.1}
  - {start: [94, 5], perception_radius: 4, eta: 0.3}
  - {start: [5, 94], perception_radius: 5, eta: 0.2}
  - {start: [94, 94], perception_radius: 3, eta: 0.5}
  - {start: [50, 50], perception_radius: 6, eta: 0.15}
  - {start: [25, 75], perception_radius: 4, eta: 0.4}
  - {start: [75, 25], perception_radius: 5, eta: 0.25}
  - {start: [50, 5], perception_radius: 3, eta: 0.6}
  - {start: [5, 50], perception_radius: 4, eta: 0.35}
  - {start: [94, 50], perception_radius: 5, eta: 0.2}
controller: selfish
solver: milp
