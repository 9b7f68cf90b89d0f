// Result output: builds the contract JSON and writes it via temp file + rename.
#include "output.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "json_writer.hpp"

namespace mapf {

namespace {

void write_paths(JsonWriter& json, const Instance& instance, const Paths& paths) {
  const Grid& grid = *instance.grid;
  json.begin_array();
  for (const Path& path : paths) {
    json.begin_array();
    for (int cell : path) json.begin_array().value(grid.x(cell)).value(grid.y(cell)).end_array();
    json.end_array();
  }
  json.end_array();
}

// One letter per timestep after the first: the move from cell t to cell t + 1.
char move_letter(const Grid& grid, int from, int to) {
  const int dx = grid.x(to) - grid.x(from);
  const int dy = grid.y(to) - grid.y(from);
  if (dx == 0 && dy == 0) return 'w';
  if (dx == 0 && dy == -1) return 'u';
  if (dx == 0 && dy == 1) return 'd';
  if (dx == -1 && dy == 0) return 'l';
  if (dx == 1 && dy == 0) return 'r';
  throw std::runtime_error("path jumps between non-adjacent cells; cannot write it as moves");
}

void write_moves(JsonWriter& json, const Instance& instance, const Paths& paths) {
  const Grid& grid = *instance.grid;
  json.begin_object();
  json.key("starts").begin_array();
  for (const Path& path : paths) {
    if (path.empty())
      throw std::runtime_error("an agent has an empty path; cannot write it as moves");
    json.begin_array().value(grid.x(path.front())).value(grid.y(path.front())).end_array();
  }
  json.end_array();
  json.key("moves").begin_array();
  std::string letters;
  for (const Path& path : paths) {
    letters.clear();
    for (std::size_t t = 1; t < path.size(); ++t)
      letters += move_letter(grid, path[t - 1], path[t]);
    json.value(letters);
  }
  json.end_array();
  json.end_object();
}

void write_optional(JsonWriter& json, const std::string& name, const std::optional<double>& v) {
  json.key(name);
  if (v) {
    json.value(*v);
  } else {
    json.null();
  }
}

}  // namespace

PathFormat parse_path_format(const std::string& text) {
  if (text == "xy") return PathFormat::Xy;
  if (text == "moves") return PathFormat::Moves;
  throw std::invalid_argument("bad value '" + text + "' for --path-format (want xy or moves)");
}

std::string result_json(const std::string& solver, const Instance& instance,
                        const SolverResult& result, PathFormat format) {
  const bool solved = result.status == Status::Solved;
  std::optional<double> first = result.first_solution_cpu_seconds;
  if (!first && solved) first = result.cpu_seconds;
  JsonWriter json;
  json.begin_object();
  json.key("solver").value(solver);
  json.key("status").value(status_name(result.status));
  json.key("message").value(result.message);
  json.key("num_agents").value(instance.num_agents());
  json.key("cpu_seconds").value(result.cpu_seconds);
  write_optional(json, "first_solution_cpu_seconds", first);
  json.key("soc");
  solved ? json.value(sum_of_costs(result.paths, instance)) : json.null();
  json.key("makespan");
  solved ? json.value(makespan(result.paths, instance)) : json.null();
  json.key("agents_at_goal").value(agents_at_goal(result.paths, instance));
  json.key("lower_bound");
  result.lower_bound ? json.value(*result.lower_bound) : json.null();
  json.key("counters").begin_object();
  for (const auto& counter : result.counters) json.key(counter.first).value(counter.second);
  json.end_object();
  json.key("paths");
  if (result.paths.empty() || format == PathFormat::Moves) {
    json.null();
  } else {
    write_paths(json, instance, result.paths);
  }
  if (format == PathFormat::Moves) {
    json.key("path_moves");
    if (result.paths.empty()) {
      json.null();
    } else {
      write_moves(json, instance, result.paths);
    }
  }
  json.end_object();
  return json.str() + "\n";
}

void write_result(const std::string& path, const std::string& solver, const Instance& instance,
                  const SolverResult& result, PathFormat format) {
  const std::string text = result_json(solver, instance, result, format);
  const std::string temporary = path + ".tmp." + std::to_string(getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write output file '" + temporary + "'");
    out << text;
    out.flush();
    if (!out) {
      std::remove(temporary.c_str());
      throw std::runtime_error("failed writing output file '" + temporary + "'");
    }
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    std::remove(temporary.c_str());
    throw std::runtime_error("cannot rename output into '" + path + "'");
  }
}

}  // namespace mapf
