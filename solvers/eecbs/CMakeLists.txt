# eecbs: CBS / EECBS on the shared core (low-level search pieces live in core/).
qdm_solver(eecbs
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
