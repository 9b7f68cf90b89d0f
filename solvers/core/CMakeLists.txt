# mapf_core: grid, MovingAI I/O, options, deadline, distances, validator, JSON output,
# and shared low-level search pieces. Every core/*.cpp is part of the library, so adding
# a shared file needs no edit here (re-run cmake to pick it up).
file(GLOB core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mapf_core STATIC ${core_sources})
target_include_directories(mapf_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(mapf_core PUBLIC cxx_std_17)
target_link_libraries(mapf_core PUBLIC Threads::Threads)

# Self-test of the core's building blocks (ctest; run by tests/test_solver_core_pibt.py,
# which also passes it a folder for the run_solver checks).
add_executable(mapf_core_test tests/core_test.cpp)
target_link_libraries(mapf_core_test PRIVATE mapf_core)
add_test(NAME mapf_core_test COMMAND mapf_core_test)
