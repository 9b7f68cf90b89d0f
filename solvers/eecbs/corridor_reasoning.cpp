// Corridor reasoning (Li et al., pairwise symmetry reasoning): if a1 must cross the
// corridor from e1 to e2 while a2 crosses it from e2 to e1, then in every solution a1
// reaches e2 no earlier than min(t2(e1) + k, t1'(e2)) or a2 reaches e1 no earlier than
// min(t1(e2) + k, t2'(e1)), where t(e) is the earliest arrival, t'(e) the earliest
// arrival avoiding the corridor and k its length. The two range constraints split that.
#include "corridor_reasoning.hpp"

#include <algorithm>
#include <cstdlib>
#include <utility>

namespace eecbs {

namespace {

int degree(const mapf::Grid& grid, int cell) {
  return static_cast<int>(grid.neighbors(cell).size());
}

int cell_at(const mapf::Path& path, int t) {
  return path[std::min<int>(t, static_cast<int>(path.size()) - 1)];
}

// Walks back from t while the agent is inside the corridor; returns the entry time.
int entering_time(const mapf::Grid& grid, const mapf::Path& path, int other_goal, int t) {
  t = std::min<int>(t, static_cast<int>(path.size()) - 1);
  while (t > 0 && path[t] != path.front() && path[t] != other_goal && degree(grid, path[t]) == 2) {
    --t;
  }
  return t;
}

// Walks along degree-2 cells from `cell` through `first` until an endpoint or a cell of
// another degree; returns the cell reached and the number of edges walked.
std::pair<int, int> walk_corridor(const mapf::Grid& grid, int cell, int first, int end0, int end1) {
  int prev = cell, cur = first, length = 1;
  while (cur != end0 && cur != end1 && degree(grid, cur) == 2 && length <= grid.size()) {
    const auto& nbrs = grid.neighbors(cur);
    const int next = nbrs[0] == prev ? nbrs[1] : nbrs[0];
    prev = cur;
    cur = next;
    ++length;
  }
  return {cur, length};
}

// Length of the corridor between e0 and e1 through `cell`, and one edge inside it;
// 0 when `cell` does not lie on a chain of degree-2 cells joining them.
int corridor_length(const mapf::Grid& grid, int cell, int e0, int e1, int& edge_from,
                    int& edge_to) {
  const auto& nbrs = grid.neighbors(cell);
  if (cell == e0 || cell == e1) {
    const int other = cell == e0 ? e1 : e0;
    for (int nbr : nbrs) {
      auto [end, length] = walk_corridor(grid, cell, nbr, e0, e1);
      if (end == other) {
        edge_from = cell;
        edge_to = nbr;
        return length;
      }
    }
    return 0;
  }
  if (nbrs.size() != 2) return 0;
  auto [end_a, len_a] = walk_corridor(grid, cell, nbrs[0], e0, e1);
  auto [end_b, len_b] = walk_corridor(grid, cell, nbrs[1], e0, e1);
  if (!((end_a == e0 && end_b == e1) || (end_a == e1 && end_b == e0))) return 0;
  edge_from = cell;
  edge_to = nbrs[0];
  return len_a + len_b;
}

bool visits_after(const mapf::Path& path, int cell, int t) {
  for (int i = t; i < static_cast<int>(path.size()); ++i) {
    if (path[i] == cell) return true;
  }
  return false;
}

}  // namespace

ConflictPtr find_corridor_conflict(const Conflict& conflict, const HLNode& node,
                                   SearchContext& context) {
  if (conflict.type != ConflictType::Standard) return nullptr;
  const mapf::Grid& grid = context.grid();
  int t = conflict.t;
  int corridor_cell = -1;
  if (degree(grid, conflict.cell1) == 2) {
    corridor_cell = conflict.cell1;
    if (conflict.is_edge()) --t;  // a1 was at cell1 one step earlier
  } else if (conflict.is_edge() && degree(grid, conflict.cell2) == 2) {
    corridor_cell = conflict.cell2;
  }
  if (corridor_cell < 0 || t < 1) return nullptr;

  int a[2] = {conflict.a1, conflict.a2};
  const mapf::Path* p[2] = {&context.path(a[0]), &context.path(a[1])};
  if (p[0]->size() <= 1 || p[1]->size() <= 1) return nullptr;
  int enter[2];
  for (int i = 0; i < 2; ++i) enter[i] = entering_time(grid, *p[i], p[1 - i]->back(), t);
  if (enter[0] > enter[1]) {
    std::swap(enter[0], enter[1]);
    std::swap(a[0], a[1]);
    std::swap(p[0], p[1]);
  }
  // a[i] enters at e[i] and must leave through the other end e[1 - i].
  const int e[2] = {cell_at(*p[0], enter[0]), cell_at(*p[1], enter[1])};
  if (e[0] == e[1]) return nullptr;
  for (int i = 0; i < 2; ++i) {
    if (!visits_after(*p[i], e[1 - i], enter[i])) return nullptr;
  }
  int edge_from = -1, edge_to = -1;
  const int k = corridor_length(grid, corridor_cell, e[0], e[1], edge_from, edge_to);
  if (k <= 0) return nullptr;

  int arrive[2], bypass[2];
  for (int i = 0; i < 2; ++i) {
    mapf::ConstraintTable table = context.table_for(node, a[i]);
    const int start = context.problem().agents[a[i]].start;
    arrive[i] = context.travel_time(table, start, e[1 - i], mapf::kForever);
    table.block_edge(edge_from, edge_to, 0, mapf::kForever);
    table.block_edge(edge_to, edge_from, 0, mapf::kForever);
    bypass[i] = arrive[i] >= mapf::kForever
                    ? mapf::kForever
                    : context.travel_time(table, start, e[1 - i], arrive[i] + 2 * k + 2);
  }
  if (arrive[0] >= mapf::kForever || arrive[1] >= mapf::kForever) return nullptr;
  if (std::abs(arrive[0] - arrive[1]) > k || bypass[0] <= arrive[0] || bypass[1] <= arrive[1]) {
    return nullptr;
  }
  const int until0 = std::min(bypass[0] - 1, arrive[1] + k);
  const int until1 = std::min(bypass[1] - 1, arrive[0] + k);
  const Constraint c0 = Constraint::range(a[0], e[1], 0, until0);
  const Constraint c1 = Constraint::range(a[1], e[0], 0, until1);
  if (!path_violates(*p[0], c0) || !path_violates(*p[1], c1)) return nullptr;
  auto corridor = std::make_shared<Conflict>(conflict);
  corridor->type = ConflictType::Corridor;
  corridor->a1 = a[0];
  corridor->a2 = a[1];
  corridor->secondary = std::min(until0, until1);
  corridor->constraints1 = {c0};
  corridor->constraints2 = {c1};
  return corridor;
}

}  // namespace eecbs
