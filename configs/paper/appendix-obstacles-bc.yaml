# The appendix's obstacles x "std of BC" archive, with the authors' std of BC
# (penultimate_count_std: the path-end count std their code computed; betweenness_std is
# the exact one). The paper's run optimised the repair's similarity score and ran PBS on
# the maps afterwards; this project has no such objective, so PBS's runtime is the objective.
# Reproduces the authors' runs: CMA-ME, 5 x 20 maps per iteration, full CMA-ES, the
# start/goal rule; ranges as theirs; values beyond an edge in the edge cell.
name: paper-appendix-obstacles-bc
seed: 0
map:
  height: 32
  width: 32
  obstacle_bounds: [307, 717]            # 30% to 70% of the cells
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
  agents: 50
algorithms:
  - {name: pbs, time_limit: 20}
objective:
  realization: single
  metric: runtime
measures:
  - {name: obstacles, low: 307, high: 717, bins: 80}
  - {name: penultimate_count_std, low: 0.0003, high: 0.0008, bins: 80}
repair:
  time_limit: 1
