# The paper's EECBS experiment (w = 1.5).
name: paper-eecbs
seed: 0
map:
  height: 32
  width: 32
  obstacle_bounds: [307, 717]            # 30% to 70% of the cells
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
  - {name: eecbs, time_limit: 20}
objective:
  realization: single
  metric: runtime
measures:
  # obstacle cell index = floor((n - 307.2) / 5.12), as the released map names show
  - {name: obstacles, low: 307.2, high: 716.8, bins: 80}
  # The paper states [0, 1] for its KL; ours (3x3 patterns, KL(map || mazes), eps 1e-4,
  # see workers/measures) spreads generated maps over about [0.5, 6], hence [0, 6].
  - {name: tile_kl, low: 0.0, high: 6.0, bins: 80}
repair:
  time_limit: 10
