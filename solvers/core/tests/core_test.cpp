// mapf_core_test: checks of grid, readers, paths, validator, options and JSON output.
// Prints one line per failed check and exits 1 if any failed.
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "checker.hpp"
#include "distance_table.hpp"
#include "json_writer.hpp"
#include "movingai.hpp"
#include "options.hpp"
#include "output.hpp"
#include "paths.hpp"
#include "solver_main.hpp"
#include "validator.hpp"

namespace {

using mapf::Checker;

mapf::Grid small_grid() {
  std::istringstream text(
      "type octile\r\nheight 3\r\nwidth 4 \r\nmap\r\n....\r\n.@..  \r\n....\r\n");
  return mapf::parse_map(text, "small.map");
}

void check_grid_and_readers(Checker& c) {
  const mapf::Grid grid = small_grid();
  c.expect(grid.width() == 4 && grid.height() == 3 && grid.num_free() == 11, "grid size");
  c.expect(!grid.is_free(grid.id(1, 1)) && grid.is_free(grid.id(3, 2)), "grid free cells");
  c.expect(!grid.is_free(-1) && !grid.is_free(12), "is_free out of range");
  c.expect(grid.neighbors(grid.id(1, 0)).size() == 2, "neighbours skip obstacles");
  c.expect(grid.neighbors(grid.id(1, 1)).empty(), "blocked cell has no neighbours");
  std::istringstream scen(
      "version 1\n0\tsmall.map\t4\t3\t0\t0\t3\t2\t5\n"
      "0 small.map 4 3 3 2 0 0 5\n");
  const mapf::Instance instance = mapf::parse_scen(grid, scen, "s.scen", 2);
  c.expect(instance.num_agents() == 2 && instance.starts[1] == grid.id(3, 2), "scen rows");
  bool threw = false;
  try {
    std::istringstream short_scen("version 1\n0\tsmall.map\t4\t3\t0\t0\t3\t2\t5\n");
    mapf::parse_scen(grid, short_scen, "s.scen", 2);
  } catch (const std::runtime_error&) {
    threw = true;
  }
  c.expect(threw, "too few scen rows throws");
  const mapf::DistanceTable distances(instance);
  c.expect(distances.get(0, grid.id(0, 0)) == 5, "distance to goal");
  c.expect(distances.get(0, grid.id(1, 1)) == mapf::kInfinity, "blocked cell unreachable");
}

void check_paths(Checker& c) {
  c.expect(mapf::arrival_time({1, 2, 3, 3, 3}, 3) == 2, "arrival excludes trailing waits");
  c.expect(mapf::arrival_time({3, 2, 3}, 3) == 2, "arrival is the last arrival");
  c.expect(mapf::arrival_time({1, 2}, 3) == -1, "no arrival");
  const mapf::Paths paths = mapf::paths_from_configs({{0, 5}, {1, 5}, {2, 6}}, 2);
  c.expect(
      paths.size() == 2 && paths[0] == mapf::Path({0, 1, 2}) && paths[1] == mapf::Path({5, 5, 6}),
      "paths from configs");
}

void check_validator(Checker& c) {
  const mapf::Grid grid = small_grid();
  mapf::Instance instance;
  instance.grid = &grid;
  instance.starts = {grid.id(0, 0), grid.id(2, 0)};
  instance.goals = {grid.id(2, 0), grid.id(0, 0)};
  const auto check = [&](const mapf::Paths& paths, bool goals) {
    return mapf::validate(instance, paths, goals);
  };
  const int a = grid.id(0, 0), b = grid.id(1, 0), d = grid.id(2, 0);
  const int below_a = grid.id(0, 1), below_d = grid.id(2, 1), far = grid.id(3, 0);
  c.expect(!check({{a, b}, {d, b}}, false).ok, "vertex conflict detected");
  c.expect(!check({{a, b, d}, {d, b}}, false).ok, "vertex conflict detected (2)");
  c.expect(!check({{a, b}, {d, d, b}}, false).ok, "conflict with a finished agent");
  c.expect(!check({{a, b, d}, {d, d, d}}, false).ok, "vertex conflict at goal");
  c.expect(check({{a, b, d}, {d, below_d, grid.id(2, 2), grid.id(1, 2), grid.id(0, 2), below_a, a}},
                 true)
               .ok,
           "valid detour solution");
  const mapf::Paths swap = {{b, d}, {d, b}};
  mapf::Instance swap_instance = instance;
  swap_instance.starts = {b, d};
  c.expect(!mapf::validate(swap_instance, swap, false).ok, "swap conflict detected");
  c.expect(!check({{a, d}, {d, far}}, false).ok, "jump detected");
  c.expect(!check({{a, grid.id(1, 1)}, {d}}, false).ok, "obstacle detected");
  c.expect(!check({{b}, {d}}, false).ok, "wrong start detected");
  c.expect(!check({{a}, {d}}, true).ok && check({{a}, {d}}, false).ok, "require_goals");
  c.expect(!check({{a}}, false).ok && !check({{a}, {}}, false).ok, "path count / empty");
  c.expect(check({{a, b}, {d, far}}, false).ok, "following is allowed");
}

void check_options(Checker& c) {
  const auto parse = [](std::vector<std::string> args) {
    mapf::ArgParser parser("t");
    parser.add_double("suboptimality", 1.5, "w");
    parser.add_flag("no-swap", false, "flag");
    std::vector<char*> argv{const_cast<char*>("t")};
    for (std::string& arg : args) argv.push_back(arg.data());
    mapf::CommonOptions options = parser.parse(static_cast<int>(argv.size()), argv.data());
    return std::make_pair(
        options, parser.get_double("suboptimality") + (parser.get_flag("no-swap") ? 100.0 : 0.0));
  };
  const std::vector<std::string> base{"--map",    "m", "--scen",   "s",
                                      "--agents", "3", "--output", "o"};
  auto parsed = parse(base);
  c.expect(parsed.first.agents == 3 && parsed.first.makespan_limit == 1000 &&
               parsed.first.seed == 0 && parsed.second == 1.5,
           "defaults");
  std::vector<std::string> more = base;
  for (const char* arg : {"--suboptimality=1.2", "--no-swap", "--seed", "4000000000"}) {
    more.push_back(arg);
  }
  parsed = parse(more);
  c.expect(parsed.first.seed == 4000000000u && parsed.second == 101.2, "solver flags");
  for (const std::vector<std::string>& extra : {std::vector<std::string>{"--bogus", "1"},
                                                {"--agents", "2"},
                                                {"--time-limit", "x"},
                                                {"--suboptimality"},
                                                {"--seed", "1.5"}}) {
    std::vector<std::string> args = base;
    args.insert(args.end(), extra.begin(), extra.end());
    bool threw = false;
    try {
      parse(args);
    } catch (const mapf::UsageError&) {
      threw = true;
    }
    c.expect(threw, "usage error for " + extra.front());
  }
}

void check_json(Checker& c) {
  c.expect(mapf::json_quote("a\"b\\c\n\x01") == "\"a\\\"b\\\\c\\n\\u0001\"", "escaping");
  c.expect(mapf::json_quote("\xff"
                            "ok\xc3\xa9") == "\"?ok\xc3\xa9\"",
           "utf-8 sanitising");
  mapf::JsonWriter json;
  json.begin_object().key("a").begin_array().value(1).value(2.5).null().end_array();
  json.key("b").value(2.0).end_object();
  c.expect(json.str() == "{\"a\":[1,2.5,null],\"b\":2.0}", "writer output: " + json.str());
  const mapf::Grid grid = small_grid();
  mapf::Instance instance;
  instance.grid = &grid;
  instance.starts = {grid.id(0, 0)};
  instance.goals = {grid.id(1, 0)};
  mapf::SolverResult result;
  result.status = mapf::Status::Solved;
  result.cpu_seconds = 0.5;
  result.paths = {{grid.id(0, 0), grid.id(1, 0), grid.id(1, 0)}};
  const std::string text = mapf::result_json("x", instance, result);
  c.expect(text.find("\"soc\":1,\"makespan\":1,\"agents_at_goal\":1") != std::string::npos,
           "result measures: " + text);
  c.expect(text.find("\"first_solution_cpu_seconds\":0.5") != std::string::npos,
           "first solution defaults to cpu_seconds");
  c.expect(text.find("\"paths\":[[[0,0],[1,0],[1,0]]]") != std::string::npos, "paths as [x,y]");
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// run_solver end to end with fake solvers: an invalid "solved" answer must become an
// error, an escaping exception must become an error, a valid answer stays solved.
void check_run_solver(Checker& c, const std::string& dir) {
  const std::string map = dir + "/rs.map";
  const std::string scen = dir + "/rs.scen";
  const std::string out = dir + "/rs.json";
  std::ofstream(map) << "type octile\nheight 1\nwidth 3\nmap\n...\n";
  std::ofstream(scen) << "version 1\n0\trs.map\t3\t1\t0\t0\t2\t0\t2\n";
  std::vector<std::string> args{"fake",     "--map", map,        "--scen", scen,
                                "--agents", "1",     "--output", out};
  std::vector<char*> argv;
  for (std::string& arg : args) argv.push_back(arg.data());
  const auto run = [&](const mapf::SolveFunction& solve) {
    std::remove(out.c_str());
    const int code =
        mapf::run_solver(static_cast<int>(argv.size()), argv.data(), "fake", nullptr, solve);
    return std::make_pair(code, read_file(out));
  };
  const auto answer = [](mapf::Path path) {
    return [path](const mapf::Instance&, const mapf::CommonOptions&, const mapf::ArgParser&) {
      mapf::SolverResult result;
      result.status = mapf::Status::Solved;
      result.paths = {path};
      return result;
    };
  };
  auto [code, text] = run(answer({0, 2}));
  c.expect(code == 0 && text.find("\"status\":\"error\"") != std::string::npos &&
               text.find("jump") != std::string::npos &&
               text.find("\"paths\":null") != std::string::npos,
           "invalid solution becomes error: " + text);
  std::tie(code, text) = run(answer({0, 1}));
  c.expect(code == 0 && text.find("\"status\":\"error\"") != std::string::npos,
           "solution short of the goal becomes error");
  std::tie(code, text) = run(answer({0, 1, 2}));
  c.expect(code == 0 && text.find("\"status\":\"solved\",\"message\":\"\"") != std::string::npos &&
               text.find("\"soc\":2") != std::string::npos,
           "valid solution stays solved: " + text);
  std::tie(code, text) =
      run([](const mapf::Instance&, const mapf::CommonOptions&,
             const mapf::ArgParser&) -> mapf::SolverResult { throw std::runtime_error("boom"); });
  c.expect(code == 0 && text.find("boom") != std::string::npos &&
               text.find("\"status\":\"error\"") != std::string::npos,
           "exception becomes error");
}

}  // namespace

int main(int argc, char** argv) {
  Checker checker;
  check_grid_and_readers(checker);
  check_paths(checker);
  check_validator(checker);
  check_options(checker);
  check_json(checker);
  if (argc > 1) check_run_solver(checker, argv[1]);
  return checker.finish();
}
