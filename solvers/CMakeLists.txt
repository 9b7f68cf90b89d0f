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
