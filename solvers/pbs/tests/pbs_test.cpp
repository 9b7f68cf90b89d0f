// pbs_test: checks of the priority graph, the pairwise conflict test and PBS's search rules.
// Prints one line per failed check and exits 1 if any failed.
#include <string>
#include <vector>

#include "checker.hpp"
#include "grid.hpp"
#include "instance.hpp"
#include "path_conflict.hpp"
#include "pbs_search.hpp"
#include "priority_graph.hpp"

namespace {

using mapf::Checker;

// A grid from rows of '.' (free) and '@' (blocked).
mapf::Grid grid_of(const std::vector<std::string>& rows) {
  const int height = static_cast<int>(rows.size());
  const int width = static_cast<int>(rows.front().size());
  std::vector<bool> free_cells;
  for (const std::string& row : rows) {
    for (char cell : row) free_cells.push_back(cell == '.');
  }
  return mapf::Grid(width, height, free_cells, "test");
}

void check_priority_graph(Checker& c) {
  pbs::PriorityGraph graph(4);
  graph.add(0, 2);
  graph.add(0, 1);
  graph.add(1, 3);
  const std::vector<char> above0 = graph.higher_than(0);
  c.expect(above0 == std::vector<char>({0, 1, 1, 1}), "higher_than is transitive");
  const std::vector<char> below3 = graph.lower_than(3);
  c.expect(below3 == std::vector<char>({1, 1, 0, 0}), "lower_than is transitive");
  // The reference's order: roots 0..n-1, higher neighbours in increasing agent order, so
  // from 0 it visits 1 (then 3) before 2, whatever the order the edges were added in.
  c.expect(graph.topological_ranks() == std::vector<int>({3, 1, 2, 0}),
           "topological ranks follow the reference's visiting order");
  graph.remove(0, 1);
  c.expect(graph.higher_than(0) == std::vector<char>({0, 0, 1, 0}), "remove drops the edge");
  graph.clear();
  c.expect(graph.topological_ranks() == std::vector<int>({0, 1, 2, 3}), "clear empties");
}

void check_path_conflict(Checker& c) {
  c.expect(pbs::paths_conflict({0, 1, 2}, {4, 1, 5}), "vertex conflict");
  c.expect(pbs::paths_conflict({0, 1, 2}, {1, 0, 3}), "swap conflict");
  c.expect(pbs::paths_conflict({7}, {5, 6, 7, 8}), "passing a parked agent is a conflict");
  c.expect(!pbs::paths_conflict({0, 1, 2}, {3, 4, 5}), "disjoint paths");
  c.expect(!pbs::paths_conflict({0, 1, 2}, {2, 3, 4}), "following is no conflict");
}

void check_search_rules(Checker& c) {
  // Two agents cross the centre of a 3x3 room: one root conflict, two children of equal
  // cost. The reference pushes the second child ("1 below 0") on top on a tie, so agent 1
  // is the one that waits and the search ends after two expansions.
  const mapf::Grid room = grid_of({"...", "...", "..."});
  mapf::Instance crossing;
  crossing.grid = &room;
  crossing.starts = {room.id(0, 1), room.id(1, 0)};
  crossing.goals = {room.id(2, 1), room.id(1, 2)};
  pbs::PbsSettings settings;
  settings.time_limit = 10.0;
  const mapf::SolverResult solved = pbs::PbsSearch(crossing, settings).solve();
  c.expect(solved.status == mapf::Status::Solved, "crossing is solved");
  c.expect(solved.counters.at("high_level_expanded") == 2, "crossing: two expansions");
  c.expect(solved.counters.at("high_level_generated") == 3, "crossing: root and two children");
  c.expect(solved.paths.size() == 2 && solved.paths[0].size() == 3 && solved.paths[1].size() == 4,
           "crossing: on a cost tie the second child (agent 1 yields) is explored first");

  // A corridor swap with a pocket: each ordering lets the high agent walk straight
  // through, so both children fail and the stack empties after the root.
  const mapf::Grid pocket = grid_of({"...", "@.@"});
  mapf::Instance swap;
  swap.grid = &pocket;
  swap.starts = {pocket.id(0, 0), pocket.id(2, 0)};
  swap.goals = {pocket.id(2, 0), pocket.id(0, 0)};
  const mapf::SolverResult failed = pbs::PbsSearch(swap, settings).solve();
  c.expect(failed.status == mapf::Status::NoSolution, "pocket swap is no_solution");
  c.expect(failed.counters.at("high_level_expanded") == 1, "pocket swap: root only");
  c.expect(failed.counters.at("high_level_generated") == 1, "pocket swap: both children pruned");

  settings.time_limit = 0.0;
  const mapf::SolverResult late = pbs::PbsSearch(crossing, settings).solve();
  c.expect(late.status == mapf::Status::Timeout, "an expired budget is a timeout");
}

}  // namespace

int main() {
  Checker checker;
  check_priority_graph(checker);
  check_path_conflict(checker);
  check_search_rules(checker);
  return checker.finish();
}
