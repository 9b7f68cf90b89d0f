# pbs: Priority-Based Search; its SIPP low level and reservation table are in core/.
qdm_solver(pbs pbs_search.cpp priority_graph.cpp path_conflict.cpp)
