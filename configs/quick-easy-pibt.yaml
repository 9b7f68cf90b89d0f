# Beyond the paper: easy maps for PIBT (maximise RSR instead of minimising it).
name: quick-easy-pibt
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
  agents: 150
algorithms:
  - {name: pibt, time_limit: 20, makespan_limit: 1000}
objective:
  realization: single
  metric: rsr
  direction: easy
measures:
  - {name: obstacles, low: 307, high: 717, bins: 20}
  - {name: tile_kl, low: 0.0, high: 1.0, bins: 20, reference: all-mapf}
repair:
  time_limit: 1
