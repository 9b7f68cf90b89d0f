# QD-MAPPER C++ solvers: the shared core, then every solvers/<name>/ with a CMakeLists.txt.
cmake_minimum_required(VERSION 3.16)
project(qdm_solvers LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

add_compile_options(-Wall -Wextra)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Threads REQUIRED)
# Component tests of the core and the solvers: `ctest --test-dir solvers/build`.
enable_testing()

add_subdirectory(core)

# qdm_solver(<name> <source>...): a solver's search as the library <name>_search (its
# sources, on the core), the binary <name> from main.cpp and, where
# tests/<name>_test.cpp exists, its component test (ctest; run by
# tests/test_solver_components.py).
function(qdm_solver name)
  add_library(${name}_search STATIC ${ARGN})
  target_include_directories(${name}_search PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name}_search PUBLIC mapf_core Threads::Threads)
  add_executable(${name} main.cpp)
  target_link_libraries(${name} PRIVATE ${name}_search)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/${name}_test.cpp)
    add_executable(${name}_test tests/${name}_test.cpp)
    target_include_directories(${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/core/tests)
    target_link_libraries(${name}_test PRIVATE ${name}_search)
    add_test(NAME ${name}_test COMMAND ${name}_test)
  endif()
endfunction()

# Each solver lives in its own folder; adding one never requires editing this file.
file(GLOB solver_lists RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT solver_lists)
foreach(list_file IN LISTS solver_lists)
  get_filename_component(solver_dir ${list_file} DIRECTORY)
  if(NOT solver_dir STREQUAL "core" AND NOT solver_dir MATCHES "^build")
    add_subdirectory(${solver_dir})
  endif()
endforeach()
