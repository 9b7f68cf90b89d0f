# pbs: Priority-Based Search; its SIPP low level and reservation table are in core/.
add_executable(pbs
  main.cpp
  pbs_search.cpp
  priority_graph.cpp
  path_conflict.cpp
)
target_link_libraries(pbs PRIVATE mapf_core)
