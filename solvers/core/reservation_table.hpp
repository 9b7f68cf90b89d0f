// ReservationTable: per-cell safe intervals left free by hard (higher-priority) paths,
// split into runs that do or do not collide with soft (other agents') paths.
#pragma once

#include <utility>
#include <vector>

#include "paths.hpp"

namespace pbs {

// Open end of an interval: an agent that has finished its path stays there for ever.
inline constexpr int kForever = 1 << 29;

// A maximal run of timesteps [low, high) in which a cell is free of hard constraints and
// either collides with some soft path at every timestep (soft_collision) or at none.
struct SafeInterval {
  int low;
  int high;
  bool soft_collision;
};

// Built once per low-level search: add the hard and soft paths, then query cells. Cell
// data is built lazily on the first query and only touched cells are reset by clear(),
// so one table can be reused cheaply across many searches on the same grid.
class ReservationTable {
 public:
  explicit ReservationTable(int num_cells);

  void clear();
  // The path's agent occupies its cells (and stays at its last cell for ever); its moves
  // forbid the opposite move at the same timestep (swap conflicts).
  void add_hard_path(const mapf::Path& path);
  // Same occupancy, but only counted as collisions for tie-breaking.
  void add_soft_path(const mapf::Path& path);

  // Safe intervals of `cell` in increasing time order; consecutive entries with
  // high == next.low belong to the same hard-free stretch.
  const std::vector<SafeInterval>& intervals(int cell);
  // First timestep from which `cell` is never hard-blocked again.
  int holding_time(int cell) const;
  // Whether moving from `from` to `to`, arriving at `arrival`, swaps with a hard path.
  bool hard_edge_blocked(int from, int to, int arrival) const;
  // Whether that move swaps with a soft path.
  bool soft_edge_used(int from, int to, int arrival) const;

 private:
  // [first, second) timesteps during which a cell is occupied.
  using Range = std::pair<int, int>;
  // (from cell, arrival timestep) of a move that ends in the indexed cell.
  using Move = std::pair<int, int>;

  void touch(int cell);
  void add_path(const mapf::Path& path, std::vector<std::vector<Range>>& occupied,
                std::vector<std::vector<Move>>& moves);
  void build(int cell);
  static std::vector<Range> merged(std::vector<Range> ranges);
  static bool contains_move(const std::vector<Move>& moves, int from, int arrival);

  std::vector<std::vector<Range>> hard_;
  std::vector<std::vector<Range>> soft_;
  std::vector<std::vector<Move>> hard_moves_;
  std::vector<std::vector<Move>> soft_moves_;
  std::vector<std::vector<SafeInterval>> intervals_;
  std::vector<char> built_;
  std::vector<char> touched_;
  std::vector<int> touched_cells_;
};

}  // namespace pbs
