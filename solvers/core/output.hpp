// Result output: the JSON object of solvers/README.md, written atomically.
#pragma once

#include <string>

#include "instance.hpp"
#include "result.hpp"

namespace mapf {

// How paths are spelled in the output: `Xy` is the readable `paths` list of [x, y] per
// timestep; `Moves` is the compact `path_moves` object (a start per agent and one letter
// per timestep: u, d, l, r, w), which the worker asks for with --path-format moves.
enum class PathFormat { Xy, Moves };

// Parses the --path-format value ("xy" or "moves"); throws std::invalid_argument otherwise.
PathFormat parse_path_format(const std::string& text);

// The JSON text of a result (soc/makespan only when solved; paths when non-empty).
std::string result_json(const std::string& solver, const Instance& instance,
                        const SolverResult& result, PathFormat format = PathFormat::Xy);

// Writes result_json to `path` via a temporary file in the same directory and a rename.
// Throws std::runtime_error when the file cannot be written.
void write_result(const std::string& path, const std::string& solver, const Instance& instance,
                  const SolverResult& result, PathFormat format = PathFormat::Xy);

}  // namespace mapf
