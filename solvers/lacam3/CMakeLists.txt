# lacam3: LaCAM* (engineered, after Okumura's lacam3) on the shared mapf_core.
add_executable(lacam3
  main.cpp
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
target_link_libraries(lacam3 PRIVATE mapf_core Threads::Threads)
