# A small PIBT experiment that finishes in a few minutes on 2 cores: hard maps for PIBT.
name: quick-pibt
seed: 1
map:
  height: 32
  width: 32
  obstacle_bounds: [307, 717]     # 30% to 70% of the cells, as in the paper
generator:
  iterations: 50                  # NCA steps C
search:
  evaluations: 300                # 6 iterations of 5 emitters x 10 maps
  emitters: 5
  batch_size: 10
  sigma0: 0.5                     # the paper uses 0.2; 0.5 spreads a 300-map run wider (with 0.2 nearly every early map is empty or full)
  es: sep_cma_es
  learning_rate: 0.01
  threshold_min: 0.0
instances:
  count: 3                        # N_e instances per map
  agents: 150
algorithms:
  - name: pibt
    time_limit: 20
    makespan_limit: 1000
objective:
  realization: single
  metric: rsr                     # minimise the regularized success rate
measures:
  - {name: obstacles, low: 307, high: 717, bins: 20}
  - {name: tile_kl, low: 0.0, high: 1.0, bins: 20, reference: all-mapf}
repair:
  time_limit: 1
