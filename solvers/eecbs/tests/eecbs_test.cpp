// eecbs_test: checks of the weighted vertex cover (WDG value) and of conflict detection.
// Prints one line per failed check and exits 1 if any failed.
#include <vector>

#include "checker.hpp"
#include "conflict_detection.hpp"
#include "vertex_cover.hpp"

namespace {

using mapf::Checker;

void check_vertex_cover(Checker& c) {
  c.expect(eecbs::weighted_vertex_cover({0, 0, 0, 0}, 2) == 0, "no edges: cover 0");
  c.expect(eecbs::weighted_vertex_cover({0, 3, 3, 0}, 2) == 3, "one edge: its weight");
  // A triangle of weight-1 edges needs two vertices of value 1 (a matching says 1).
  const std::vector<int> triangle = {0, 1, 1, 1, 0, 1, 1, 1, 0};
  c.expect(eecbs::weighted_vertex_cover(triangle, 3) == 2, "triangle: exact cover 2");
  c.expect(eecbs::weighted_vertex_cover(triangle, 3, 2) == 1,
           "large component: greedy matching, still a lower bound");
  // Two components: a weight-2 edge and the triangle.
  std::vector<int> two(25, 0);
  auto edge = [&two](int i, int j, int w) { two[i * 5 + j] = two[j * 5 + i] = w; };
  edge(0, 1, 2);
  edge(2, 3, 1);
  edge(3, 4, 1);
  edge(2, 4, 1);
  c.expect(eecbs::weighted_vertex_cover(two, 5) == 4, "components add up");
  // A star: the centre alone covers every edge.
  std::vector<int> star(16, 0);
  for (int leaf = 1; leaf < 4; ++leaf) star[leaf] = star[leaf * 4] = 2;
  c.expect(eecbs::weighted_vertex_cover(star, 4) == 2, "star: the centre covers all");
}

void check_conflict_detection(Checker& c) {
  std::vector<eecbs::ConflictPtr> found;
  eecbs::find_pair_conflicts(0, {0, 1, 2}, 1, {4, 1, 5}, true, found);
  c.expect(found.size() == 1 && found[0]->cell1 == 1 && found[0]->t == 1 && !found[0]->is_edge(),
           "vertex conflict at cell 1, t 1");
  found.clear();
  eecbs::find_pair_conflicts(0, {0, 1, 2}, 1, {1, 0, 3}, true, found);
  c.expect(found.size() == 1 && found[0]->is_edge() && found[0]->t == 1, "swap conflict");
  found.clear();
  eecbs::find_pair_conflicts(0, {7}, 1, {5, 6, 7, 8}, true, found);
  c.expect(!found.empty() && found[0]->type == eecbs::ConflictType::Target,
           "hitting a parked agent is a target conflict with target reasoning");
  found.clear();
  eecbs::find_pair_conflicts(0, {7}, 1, {5, 6, 7, 8}, false, found);
  c.expect(!found.empty() && found[0]->type == eecbs::ConflictType::Standard,
           "and a standard conflict without it");
  found.clear();
  eecbs::find_pair_conflicts(0, {0, 1, 2}, 1, {2, 3, 4}, true, found);
  c.expect(found.empty(), "disjoint in time: no conflict");
  std::vector<eecbs::ConflictPtr> more;
  eecbs::find_pair_conflicts(0, {0, 1, 2}, 1, {4, 1, 5}, true, found);
  eecbs::find_pair_conflicts(0, {0, 1, 2}, 2, {1, 0, 3}, true, more);
  eecbs::find_pair_conflicts(1, {4, 1, 5}, 0, {0, 1, 2}, true, more);
  c.expect(eecbs::count_conflicting_pairs(found, more, 3) == 2, "distinct conflicting pairs");
}

}  // namespace

int main() {
  Checker checker;
  check_vertex_cover(checker);
  check_conflict_detection(checker);
  return checker.finish();
}
