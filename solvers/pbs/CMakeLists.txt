# pbs: Priority-Based Search; its SIPP low level and reservation table are in core/.
add_library(pbs_search STATIC
  pbs_search.cpp
  priority_graph.cpp
  path_conflict.cpp
)
target_include_directories(pbs_search PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pbs_search PUBLIC mapf_core)

add_executable(pbs main.cpp)
target_link_libraries(pbs PRIVATE pbs_search)

# Component test (ctest; run by tests/test_solver_components.py).
add_executable(pbs_test tests/pbs_test.cpp)
target_include_directories(pbs_test PRIVATE ${PROJECT_SOURCE_DIR}/core/tests)
target_link_libraries(pbs_test PRIVATE pbs_search)
add_test(NAME pbs_test COMMAND pbs_test)
