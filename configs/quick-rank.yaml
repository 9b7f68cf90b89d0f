# Beyond the paper: rank three algorithms; maps where LaCAM3 falls furthest behind the best of the others.
name: quick-rank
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
  agents: 50
algorithms:
  - {name: lacam3, time_limit: 2}
  - {name: eecbs, time_limit: 2}
  - {name: pbs, time_limit: 2}
objective:
  realization: rank
  metric: runtime
  target: lacam3
measures:
  - {name: obstacles, low: 307, high: 717, bins: 20}
  - {name: tile_kl, low: 0.0, high: 1.0, bins: 20, reference: maze}
repair:
  time_limit: 1
