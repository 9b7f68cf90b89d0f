# lacam3: LaCAM* (engineered, after Okumura's lacam3) on the shared mapf_core.
add_library(lacam3_planner STATIC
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
target_include_directories(lacam3_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lacam3_planner PUBLIC mapf_core Threads::Threads)

add_executable(lacam3 main.cpp)
target_link_libraries(lacam3 PRIVATE lacam3_planner)

# Component test (ctest; run by tests/test_solver_components.py).
add_executable(lacam3_test tests/lacam3_test.cpp)
target_include_directories(lacam3_test PRIVATE ${PROJECT_SOURCE_DIR}/core/tests)
target_link_libraries(lacam3_test PRIVATE lacam3_planner)
add_test(NAME lacam3_test COMMAND lacam3_test)
