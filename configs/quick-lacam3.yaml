# Small LaCAM3 experiment: T = 2 s, 100 agents.
name: quick-lacam3
seed: 1
map:
  height: 32
  width: 32
  obstacle_bounds: [307, 717]
generator:
  iterations: 50
search:
  evaluations: 100
  emitters: 5
  batch_size: 10
instances:
  count: 2
  agents: 100
algorithms:
  - {name: lacam3, time_limit: 2}
objective:
  realization: single
  metric: runtime
measures:
  - {name: obstacles, low: 307, high: 717, bins: 20}
  - {name: tile_kl, low: 0.0, high: 1.0, bins: 20, reference: maze}
repair:
  time_limit: 1
