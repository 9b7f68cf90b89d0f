# Beyond the paper: the number of agents as a measure (instances vary with the map).
name: quick-agents-pbs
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
  agents_range: [10, 100]
algorithms:
  - {name: pbs, time_limit: 2}
objective:
  realization: single
  metric: runtime
measures:
  - {name: obstacles, low: 307, high: 717, bins: 20}
  - {name: agents, low: 10, high: 100, bins: 18}
repair:
  time_limit: 1
