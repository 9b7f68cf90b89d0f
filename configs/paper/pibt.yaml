# The paper's PIBT experiment: 32x32 maps, 150 agents, 10,000 evaluations, 80x80 archive.
# Reproduces the authors' runs (the code that made the released maps) where they differ
# from the paper's text: CMA-ME, 5 x 20 maps per iteration, full CMA-ES, the tile KL,
# the start/goal rule.
name: paper-pibt
seed: 0
map:
  height: 32
  width: 32
  obstacle_bounds: [307, 717]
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
  - name: pibt
    time_limit: 20
    makespan_limit: 1000          # M
objective:
  realization: single
  metric: rsr
measures:
  # As the authors' archives: 80 x 80 cells, values beyond an edge in the edge cell.
  - {name: obstacles, low: 307, high: 717, bins: 80}
  # The paper's tile KL (interior 3x3 patterns, base 512) against the authors' all-MAPF
  # reference, as their PIBT, LTF and PIBT-vs-LTF archives.
  - {name: tile_kl, low: 0.0, high: 1.0, bins: 80, reference: all-mapf}
repair:
  time_limit: 1
