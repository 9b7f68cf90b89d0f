// Constraint semantics: translation into ConstraintTable ranges and path checks.
#include "constraint.hpp"

#include <tuple>

namespace eecbs {

bool Constraint::operator<(const Constraint& o) const {
  return std::tie(type, agent, cell, cell2, t_min, t_max) <
         std::tie(o.type, o.agent, o.cell, o.cell2, o.t_min, o.t_max);
}

void apply_constraint(const Constraint& c, int agent, mapf::ConstraintTable& table) {
  switch (c.type) {
    case ConstraintType::Vertex:
      if (c.agent == agent) table.block_vertex(c.cell, c.t_min, c.t_min + 1);
      break;
    case ConstraintType::Edge:
      if (c.agent == agent) table.block_edge(c.cell, c.cell2, c.t_min, c.t_min + 1);
      break;
    case ConstraintType::Range:
      if (c.agent == agent) table.block_vertex(c.cell, c.t_min, c.t_max + 1);
      break;
    case ConstraintType::LeqLength:
      if (c.agent == agent) {
        table.limit_length_max(c.t_min);
      } else {
        table.block_vertex(c.cell, c.t_min, mapf::kForever);
      }
      break;
    case ConstraintType::GLength:
      if (c.agent == agent) table.limit_length_min(c.t_min + 1);
      break;
  }
}

namespace {

int cell_at(const std::vector<int>& path, int t) {
  return t < static_cast<int>(path.size()) ? path[t] : path.back();
}

}  // namespace

bool path_violates(const std::vector<int>& path, const Constraint& c) {
  const int last = static_cast<int>(path.size()) - 1;
  switch (c.type) {
    case ConstraintType::Vertex:
      return cell_at(path, c.t_min) == c.cell;
    case ConstraintType::Edge:
      return c.t_min >= 1 && cell_at(path, c.t_min - 1) == c.cell &&
             cell_at(path, c.t_min) == c.cell2;
    case ConstraintType::Range:
      for (int t = c.t_min; t <= c.t_max; ++t) {
        if (cell_at(path, t) == c.cell) return true;
        if (t >= last) break;
      }
      return false;
    case ConstraintType::LeqLength:
      return last > c.t_min;
    case ConstraintType::GLength:
      return last <= c.t_min;
  }
  return false;
}

size_t ConstraintKeyHash::operator()(const ConstraintKey& key) const {
  size_t h = key.items.size();
  for (const auto& c : key.items) {
    for (int v : {static_cast<int>(c.type), c.agent, c.cell, c.cell2, c.t_min, c.t_max}) {
      h ^= static_cast<size_t>(v) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
    }
  }
  return h;
}

}  // namespace eecbs
