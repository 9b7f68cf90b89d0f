# lacam3: LaCAM* (engineered, after Okumura's lacam3) on the shared mapf_core.
qdm_solver(lacam3
  lacam3_solver.cpp
  planner.cpp
  hnode.cpp
  pibt.cpp
  config_cost.cpp
  collision_table.cpp
  scatter.cpp
  refiner.cpp
  loss_astar.cpp
  worker_pool.cpp
)
