// Rectangle reasoning with MDDs (RM, Li et al., pairwise symmetry reasoning): when two
// agents on shortest paths cross a rectangle of Manhattan-optimal moves, every pair of
// their optimal paths collides somewhere on its far border, so instead of one vertex
// constraint each child gets a barrier (the border cells at their arrival times,
// restricted to the agent's MDD).
#include "rectangle_reasoning.hpp"

#include <cstdlib>
#include <utility>
#include <vector>

namespace eecbs {

namespace {

struct Point {
  int r;
  int c;
  bool operator==(const Point& o) const { return r == o.r && c == o.c; }
  bool operator!=(const Point& o) const { return !(*this == o); }
};

int manhattan(Point a, Point b) { return std::abs(a.r - b.r) + std::abs(a.c - b.c); }

class Rectangle {
 public:
  Rectangle(const mapf::Grid& grid, const mapf::Path& p1, const mapf::Path& p2, const mapf::Mdd& m1,
            const mapf::Mdd& m2)
      : grid_(grid), p1_(p1), p2_(p2), m1_(m1), m2_(m2) {}

  ConflictPtr find(const Conflict& conflict) const;

 private:
  Point at(const mapf::Path& p, int t) const { return {grid_.y(p[t]), grid_.x(p[t])}; }
  std::vector<int> start_candidates(const mapf::Path& p, const mapf::Mdd& m, int t) const;
  std::vector<int> goal_candidates(const mapf::Path& p, const mapf::Mdd& m, int t) const;
  bool mdd_has(const mapf::Mdd& m, int t, int row, int col) const;
  // Barrier along row `row` from column c_from to c_to, reaching c_to at time t_end.
  std::vector<Constraint> row_barrier(int agent, const mapf::Mdd& m, int row, int c_from, int c_to,
                                      int t_end) const;
  std::vector<Constraint> col_barrier(int agent, const mapf::Mdd& m, int col, int r_from, int r_to,
                                      int t_end) const;
  bool has_node_on_line(const mapf::Mdd& m, int from, int to, int fixed, int t_min,
                        bool along_row) const;
  bool barriers(int a1, int a2, Point rs, Point rg, Point s1, Point s2, int rg_t,
                std::vector<Constraint>& c1, std::vector<Constraint>& c2) const;

  const mapf::Grid& grid_;
  const mapf::Path& p1_;
  const mapf::Path& p2_;
  const mapf::Mdd& m1_;
  const mapf::Mdd& m2_;
};

bool is_rectangle(Point s1, Point s2, Point g1, Point g2) {
  if (s1 == s2 || s1 == g1 || s2 == g2) return false;
  if ((s1.r - g1.r) * (s2.r - g2.r) < 0 || (s1.c - g1.c) * (s2.c - g2.c) < 0) return false;
  return !((s1.r == g1.r && s2.c == g2.c) || (s1.c == g1.c && s2.r == g2.r));
}

Point corner_start(Point s1, Point s2, Point g1) {
  const int r = s1.r == g1.r ? s1.r : (s1.r < g1.r ? std::max(s1.r, s2.r) : std::min(s1.r, s2.r));
  const int c = s1.c == g1.c ? s1.c : (s1.c < g1.c ? std::max(s1.c, s2.c) : std::min(s1.c, s2.c));
  return {r, c};
}

Point corner_goal(Point s1, Point g1, Point g2) {
  const int r = s1.r == g1.r ? g1.r : (s1.r < g1.r ? std::min(g1.r, g2.r) : std::max(g1.r, g2.r));
  const int c = s1.c == g1.c ? g1.c : (s1.c < g1.c ? std::min(g1.c, g2.c) : std::max(g1.c, g2.c));
  return {r, c};
}

bool in_middle(Point a, Point b, Point rg) {  // a lies strictly between b and rg on both axes
  return (b.r - a.r) * (a.r - rg.r) > 0 && (b.c - a.c) * (a.c - rg.c) > 0;
}

// 2 cardinal, 1 semi-cardinal, 0 non-cardinal.
int classify(Point s1, Point s2, Point g1, Point g2, Point rg) {
  if ((s2.r - s1.r) * (s1.r - g1.r) < 0 && (s2.c - s1.c) * (s1.c - g1.c) < 0) return 0;
  if ((s1.r - s2.r) * (s2.r - g2.r) < 0 && (s1.c - s2.c) * (s2.c - g2.c) < 0) return 0;
  int card1 = 0, card2 = 0;
  const bool split_by_row = (s1.r == s2.r && (s1.c - s2.c) * (s2.c - rg.c) >= 0) ||
                            (s1.r != s2.r && (s1.r - s2.r) * (s2.r - rg.r) < 0);
  if (split_by_row) {
    card1 = rg.r == g1.r;
    card2 = rg.c == g2.c;
  } else {
    card1 = rg.c == g1.c;
    card2 = rg.r == g2.r;
  }
  return card1 + card2;
}

bool violated(const mapf::Path& path, const std::vector<Constraint>& constraints) {
  for (const auto& c : constraints) {
    if (path_violates(path, c)) return true;
  }
  return false;
}

std::vector<int> Rectangle::start_candidates(const mapf::Path& p, const mapf::Mdd& m, int t) const {
  std::vector<int> out;
  for (int s = 0; s <= t; ++s) {
    if (m.singleton_at(s, p[s]) && manhattan(at(p, s), at(p, t)) == t - s) out.push_back(s);
  }
  return out;
}

std::vector<int> Rectangle::goal_candidates(const mapf::Path& p, const mapf::Mdd& m, int t) const {
  std::vector<int> out;
  for (int g = static_cast<int>(p.size()) - 1; g >= t; --g) {
    if (m.singleton_at(g, p[g]) && manhattan(at(p, g), at(p, t)) == g - t) out.push_back(g);
  }
  return out;
}

bool Rectangle::mdd_has(const mapf::Mdd& m, int t, int row, int col) const {
  if (row < 0 || col < 0 || row >= grid_.height() || col >= grid_.width()) return false;
  return m.contains(t, grid_.id(col, row));
}

std::vector<Constraint> Rectangle::row_barrier(int agent, const mapf::Mdd& m, int row, int c_from,
                                               int c_to, int t_end) const {
  std::vector<Constraint> out;
  const int sign = c_from < c_to ? 1 : -1;
  const int t_start = t_end - std::abs(c_from - c_to);
  for (int t = std::max(t_start, 0); t <= std::min(t_end, m.num_levels() - 1); ++t) {
    const int col = c_from + (t - t_start) * sign;
    if (mdd_has(m, t, row, col)) out.push_back(Constraint::vertex(agent, grid_.id(col, row), t));
  }
  return out;
}

std::vector<Constraint> Rectangle::col_barrier(int agent, const mapf::Mdd& m, int col, int r_from,
                                               int r_to, int t_end) const {
  std::vector<Constraint> out;
  const int sign = r_from < r_to ? 1 : -1;
  const int t_start = t_end - std::abs(r_from - r_to);
  for (int t = std::max(t_start, 0); t <= std::min(t_end, m.num_levels() - 1); ++t) {
    const int row = r_from + (t - t_start) * sign;
    if (mdd_has(m, t, row, col)) out.push_back(Constraint::vertex(agent, grid_.id(col, row), t));
  }
  return out;
}

// Does the MDD pass the line just outside the rectangle (fixed row or column) in time?
bool Rectangle::has_node_on_line(const mapf::Mdd& m, int from, int to, int fixed, int t_min,
                                 bool along_row) const {
  const int sign = from < to ? 1 : -1;
  const int t_max = t_min + std::abs(from - to);
  for (int t = t_min + 1; t <= std::min(t_max, m.num_levels() - 1); ++t) {
    if (t < 0) continue;
    const int moving = from + (t - t_min) * sign;
    if (along_row ? mdd_has(m, t, fixed, moving) : mdd_has(m, t, moving, fixed)) return true;
  }
  return false;
}

bool Rectangle::barriers(int a1, int a2, Point rs, Point rg, Point s1, Point s2, int rg_t,
                         std::vector<Constraint>& c1, std::vector<Constraint>& c2) const {
  // "rows": agent 1 gets the barrier along Rg's row, agent 2 along Rg's column.
  auto assign = [&](bool first_gets_row) {
    if (first_gets_row) {
      c1 = row_barrier(a1, m1_, rg.r, rs.c, rg.c, rg_t);
      c2 = col_barrier(a2, m2_, rg.c, rs.r, rg.r, rg_t);
    } else {
      c1 = col_barrier(a1, m1_, rg.c, rs.r, rg.r, rg_t);
      c2 = row_barrier(a2, m2_, rg.r, rs.c, rg.c, rg_t);
    }
    return !c1.empty() && !c2.empty();
  };
  const int rs_t = rg_t - manhattan(rs, rg);
  const int off_r = rs.r > rg.r ? 1 : -1;
  const int off_c = rs.c > rg.c ? 1 : -1;
  if (in_middle(s1, s2, rg)) {
    if (!has_node_on_line(m2_, rs.c, rg.c, rs.r + off_r, rs_t - 1, true)) return assign(true);
    if (!has_node_on_line(m2_, rs.r, rg.r, rs.c + off_c, rs_t - 1, false)) return assign(false);
    return false;
  }
  if (in_middle(s2, s1, rg)) {
    if (!has_node_on_line(m1_, rs.c, rg.c, rs.r + off_r, rs_t - 1, true)) return assign(false);
    if (!has_node_on_line(m1_, rs.r, rg.r, rs.c + off_c, rs_t - 1, false)) return assign(true);
    return false;
  }
  if (s1.r == s2.r) return assign((s1.c - s2.c) * (s2.c - rg.c) < 0);
  return assign((s1.r - s2.r) * (s2.r - rg.r) >= 0);
}

ConflictPtr Rectangle::find(const Conflict& conflict) const {
  const int t = conflict.t;
  const Point loc = at(p1_, t);
  const auto s1s = start_candidates(p1_, m1_, t), g1s = goal_candidates(p1_, m1_, t);
  const auto s2s = start_candidates(p2_, m2_, t), g2s = goal_candidates(p2_, m2_, t);
  std::shared_ptr<Conflict> best;
  int best_type = -1, best_area = 0;
  for (int t1s : s1s) {
    for (int t1g : g1s) {
      const Point s1 = at(p1_, t1s), g1 = at(p1_, t1g);
      if (manhattan(s1, g1) != t1g - t1s) continue;
      for (int t2s : s2s) {
        for (int t2g : g2s) {
          const Point s2 = at(p2_, t2s), g2 = at(p2_, t2g);
          if (manhattan(s2, g2) != t2g - t2s || !is_rectangle(s1, s2, g1, g2)) continue;
          const Point rg = corner_goal(s1, g1, g2), rs = corner_start(s1, s2, g1);
          const int area = (std::abs(rs.r - rg.r) + 1) * (std::abs(rs.c - rg.c) + 1);
          const int type = classify(s1, s2, g1, g2, rg);
          if (type < best_type || (type == best_type && area <= best_area)) continue;
          const int rg_t = t + manhattan(rg, loc);
          std::vector<Constraint> c1, c2;
          if (!barriers(conflict.a1, conflict.a2, rs, rg, s1, s2, rg_t, c1, c2)) continue;
          if (!violated(p1_, c1) || !violated(p2_, c2)) continue;
          best_type = type;
          best_area = area;
          best = std::make_shared<Conflict>(conflict);
          best->type = ConflictType::Rectangle;
          best->constraints1 = std::move(c1);
          best->constraints2 = std::move(c2);
          best->priority = type == 2   ? Priority::Cardinal
                           : type == 1 ? Priority::Semi
                                       : Priority::Non;
          if (type == 2) return best;
        }
      }
    }
  }
  return best;
}

}  // namespace

ConflictPtr find_rectangle_conflict(const Conflict& conflict, const mapf::Grid& grid,
                                    const mapf::Path& p1, const mapf::Path& p2, const mapf::Mdd& m1,
                                    const mapf::Mdd& m2) {
  if (conflict.type != ConflictType::Standard || conflict.is_edge() || conflict.t < 1)
    return nullptr;
  if (m1.empty() || m2.empty()) return nullptr;
  if (m1.num_levels() != static_cast<int>(p1.size()) ||
      m2.num_levels() != static_cast<int>(p2.size())) {
    return nullptr;
  }
  return Rectangle(grid, p1, p2, m1, m2).find(conflict);
}

}  // namespace eecbs
