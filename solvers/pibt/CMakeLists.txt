# pibt: Priority Inheritance with Backtracking (one-step PIBT), a rule-based MAPF solver.
add_executable(pibt main.cpp planner.cpp)
target_link_libraries(pibt PRIVATE mapf_core)
