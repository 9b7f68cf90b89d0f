// Result output: builds the contract JSON and writes it via temp file + rename.
#include "output.hpp"

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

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

void write_optional(JsonWriter& json, const std::string& name, const std::optional<double>& v) {
  json.key(name);
  if (v) {
    json.value(*v);
  } else {
    json.null();
  }
}

}  // namespace

std::string result_json(const std::string& solver, const Instance& instance,
                        const SolverResult& result) {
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
  if (result.paths.empty()) {
    json.null();
  } else {
    write_paths(json, instance, result.paths);
  }
  json.end_object();
  return json.str() + "\n";
}

void write_result(const std::string& path, const std::string& solver,
                  const Instance& instance, const SolverResult& result) {
  const std::string text = result_json(solver, instance, result);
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
