# pibt: Priority Inheritance with Backtracking (one-step PIBT), a rule-based MAPF solver.
qdm_solver(pibt planner.cpp)
