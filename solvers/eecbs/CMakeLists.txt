# eecbs: CBS / EECBS on the shared core (low-level search pieces live in core/).
add_library(eecbs_search STATIC
  eecbs_solver.cpp
  cbs_search.cpp
  search_context.cpp
  node_queues.cpp
  constraint.cpp
  conflict.cpp
  conflict_detection.cpp
  conflict_classifier.cpp
  corridor_reasoning.cpp
  rectangle_reasoning.cpp
  mdd_cache.cpp
  pairwise_heuristic.cpp
  vertex_cover.cpp
  cost_to_go_model.cpp
)
target_include_directories(eecbs_search PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(eecbs_search PUBLIC mapf_core)

add_executable(eecbs main.cpp)
target_link_libraries(eecbs PRIVATE eecbs_search)

# Component test (ctest; run by tests/test_solver_components.py).
add_executable(eecbs_test tests/eecbs_test.cpp)
target_include_directories(eecbs_test PRIVATE ${PROJECT_SOURCE_DIR}/core/tests)
target_link_libraries(eecbs_test PRIVATE eecbs_search)
add_test(NAME eecbs_test COMMAND eecbs_test)
