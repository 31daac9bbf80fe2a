# The peer benchmark's setting (benchmarks/bench_peers.py): a 32 x 32 grid and 2 robots,
# beside POGEMA's 32 x 32 with 2 agents and observation radius 5.  Both sensors have
# perception radius 5; 25 victims and about 10 % obstacles as in the built-in scenario.
name: peers-32x32
seed: 0
steps: 256
grid: {width: 32, height: 32}
obstacles: {random_count: 100}
initial_certainty: {default: 0.0}
victims:
  stay_probability: 0.6
  random_count: 25
  random_health: [20, 100]
robots:
  - {start: [2, 2], perception_radius: 5, eta: 0.1}
  - {start: [29, 29], perception_radius: 5, eta: 0.3}
controller: selfish
solver: local
