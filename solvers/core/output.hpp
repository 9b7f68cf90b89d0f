// Result output: the JSON object of solvers/README.md, written atomically.
#pragma once

#include <string>

#include "instance.hpp"
#include "result.hpp"

namespace mapf {

// The JSON text of a result (soc/makespan only when solved; paths when non-empty).
std::string result_json(const std::string& solver, const Instance& instance,
                        const SolverResult& result);

// Writes result_json to `path` via a temporary file in the same directory and a rename.
// Throws std::runtime_error when the file cannot be written.
void write_result(const std::string& path, const std::string& solver,
                  const Instance& instance, const SolverResult& result);

}  // namespace mapf
