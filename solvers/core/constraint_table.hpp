// ConstraintTable: the vertex, edge and path-length constraints one agent's search obeys.
#pragma once

#include <limits>
#include <unordered_map>
#include <utility>
#include <vector>

namespace mapf {

// Timesteps at or beyond this count as "forever".
inline constexpr int kForever = std::numeric_limits<int>::max() / 4;

// Forbidden (cell, time) and (move, arrival time) ranges for a single agent, plus bounds
// on the length of its path. Ranges are half-open: [t_min, t_max).
class ConstraintTable {
 public:
  explicit ConstraintTable(int num_cells) : num_cells_(num_cells) {}

  // The agent may not be at `cell` at any t in [t_min, t_max).
  void block_vertex(int cell, int t_min, int t_max);
  // The agent may not move from `from` to `to` arriving at any t in [t_min, t_max).
  void block_edge(int from, int to, int t_min, int t_max);
  // The path must end (agent at goal for good) no later than t.
  void limit_length_max(int t);
  // The path must end no earlier than t.
  void limit_length_min(int t);

  bool vertex_blocked(int cell, int t) const;
  bool edge_blocked(int from, int to, int t) const;

  int length_min() const { return length_min_; }
  int length_max() const { return length_max_; }
  // Earliest timestep from which the agent may stay at `goal` forever (kForever if never).
  int holding_time(int goal) const;
  // After this timestep no constraint changes: the search may stop counting time.
  int last_constrained_timestep() const;
  bool empty() const { return ranges_.empty() && length_min_ == 0 && length_max_ == kForever; }

 private:
  using Ranges = std::vector<std::pair<int, int>>;
  long long edge_key(int from, int to) const {
    return static_cast<long long>(from + 1) * num_cells_ + to;
  }
  void add_range(long long key, int t_min, int t_max);
  bool blocked(long long key, int t) const;

  int num_cells_;
  std::unordered_map<long long, Ranges> ranges_;  // key: cell, or edge_key(from, to)
  int max_finite_t_ = 0;
  int length_min_ = 0;
  int length_max_ = kForever;
};

}  // namespace mapf
