# The paper's 64x64 PIBT experiment (agent count not stated in the paper: kept at 150).
# Reproduces the authors' runs (the code that made the released maps) where they differ
# from the paper's text: CMA-ME, 5 x 20 maps per iteration, full CMA-ES, the tile KL,
# the start/goal rule.
name: paper-pibt-64
seed: 0
map:
  height: 64
  width: 64
  obstacle_bounds: [1229, 2867]            # 30% to 70% of the cells
generator:
  iterations: 50
search:
  algorithm: cma-me               # what the authors ran (the paper's text says CMA-MAE)
  evaluations: 10000              # 100 iterations of 5 emitters x 20 maps
  emitters: 5
  batch_size: 20
  sigma0: 0.2
  es: cma_es                      # full covariance at 1,730 dimensions (benchmarks/results/es.md)
instances:
  count: 5                        # N_e
  method: far-bands               # the authors' start/goal rule (the paper's text says even)
  agents: 150
algorithms:
  - {name: pibt, time_limit: 20, makespan_limit: 1000}
objective:
  realization: single
  metric: rsr
measures:
  # As the authors' archives: 80 x 80 cells, values beyond an edge in the edge cell.
  - {name: obstacles, low: 1229, high: 2867, bins: 80}
  # The paper's tile KL (interior 3x3 patterns, base 512) against the authors' all-MAPF
  # reference, as their PIBT, LTF and PIBT-vs-LTF archives.
  # No 64x64 map was released; the reference follows the algorithm's 32x32 run.
  - {name: tile_kl, low: 0.0, high: 1.0, bins: 80, reference: all-mapf}
repair:
  time_limit: 1
