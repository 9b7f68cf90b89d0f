# Small PIBT vs LTF comparison: maximise |r_PIBT - r_LTF|.
name: quick-pibt-vs-ltf
seed: 1
map:
  height: 32
  width: 32
  obstacle_bounds: [307, 717]
generator:
  iterations: 50
search:
  evaluations: 50
  emitters: 5
  batch_size: 10
instances:
  count: 1
  agents: 40
algorithms:
  - {name: pibt, time_limit: 20, makespan_limit: 128}
  - {name: ltf, time_limit: 120, makespan_limit: 128}
objective:
  realization: difference
  metric: rsr
measures:
  - {name: obstacles, low: 307, high: 717, bins: 20}
  - {name: tile_kl, low: 0.0, high: 1.0, bins: 20, reference: all-mapf}
repair:
  time_limit: 1
