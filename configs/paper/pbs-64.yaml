# The paper's 64x64 PBS experiment (agent count not stated in the paper: kept at 50).
name: paper-pbs-64
seed: 0
map:
  height: 64
  width: 64
  obstacle_bounds: [1229, 2867]            # 30% to 70% of the cells
generator:
  iterations: 50
search:
  evaluations: 10000              # 200 iterations of 5 emitters x 10 maps
  emitters: 5
  batch_size: 10
  sigma0: 0.2
  es: sep_cma_es
  learning_rate: 0.01
  threshold_min: 0.0
instances:
  count: 5                        # N_e
  agents: 50
algorithms:
  - {name: pbs, time_limit: 20}
objective:
  realization: single
  metric: runtime
measures:
  - {name: obstacles, low: 1228.8, high: 2867.2, bins: 80}
  - {name: tile_kl, low: 0.0, high: 6.0, bins: 80}
repair:
  time_limit: 10
