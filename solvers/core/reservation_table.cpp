// ReservationTable: occupancy bookkeeping and lazy construction of safe intervals.
#include "reservation_table.hpp"

#include <algorithm>

namespace pbs {

ReservationTable::ReservationTable(int num_cells)
    : hard_(num_cells),
      soft_(num_cells),
      hard_moves_(num_cells),
      soft_moves_(num_cells),
      intervals_(num_cells),
      built_(num_cells, 0),
      touched_(num_cells, 0) {}

void ReservationTable::clear() {
  for (int cell : touched_cells_) {
    hard_[cell].clear();
    soft_[cell].clear();
    hard_moves_[cell].clear();
    soft_moves_[cell].clear();
    intervals_[cell].clear();
    built_[cell] = 0;
    touched_[cell] = 0;
  }
  touched_cells_.clear();
}

void ReservationTable::touch(int cell) {
  if (touched_[cell]) return;
  touched_[cell] = 1;
  touched_cells_.push_back(cell);
}

void ReservationTable::add_hard_path(const mapf::Path& path) { add_path(path, hard_, hard_moves_); }

void ReservationTable::add_soft_path(const mapf::Path& path) { add_path(path, soft_, soft_moves_); }

void ReservationTable::add_path(const mapf::Path& path, std::vector<std::vector<Range>>& occupied,
                                std::vector<std::vector<Move>>& moves) {
  if (path.empty()) return;
  int arrived = 0;
  for (int t = 1; t < static_cast<int>(path.size()); ++t) {
    if (path[t] == path[t - 1]) continue;
    touch(path[t - 1]);
    occupied[path[t - 1]].emplace_back(arrived, t);
    // The opposite move, path[t] -> path[t - 1] arriving at t, would be a swap.
    moves[path[t - 1]].emplace_back(path[t], t);
    arrived = t;
  }
  touch(path.back());
  occupied[path.back()].emplace_back(arrived, kForever);
}

std::vector<ReservationTable::Range> ReservationTable::merged(std::vector<Range> ranges) {
  std::sort(ranges.begin(), ranges.end());
  std::vector<Range> out;
  for (const Range& r : ranges) {
    if (!out.empty() && r.first <= out.back().second) {
      out.back().second = std::max(out.back().second, r.second);
    } else {
      out.push_back(r);
    }
  }
  return out;
}

void ReservationTable::build(int cell) {
  touch(cell);
  built_[cell] = 1;
  std::vector<SafeInterval>& out = intervals_[cell];
  const std::vector<Range> hard = merged(hard_[cell]);
  const std::vector<Range> soft = merged(soft_[cell]);
  std::size_t s = 0;
  int free_from = 0;
  // Walk the gaps between hard ranges; inside each gap alternate free and soft runs.
  for (std::size_t h = 0; h <= hard.size(); ++h) {
    const int free_to = h < hard.size() ? hard[h].first : kForever;
    int t = free_from;
    while (t < free_to) {
      while (s < soft.size() && soft[s].second <= t) ++s;
      if (s < soft.size() && soft[s].first <= t) {
        const int end = std::min(soft[s].second, free_to);
        out.push_back({t, end, true});
        t = end;
      } else {
        const int end = s < soft.size() ? std::min(soft[s].first, free_to) : free_to;
        out.push_back({t, end, false});
        t = end;
      }
    }
    if (h < hard.size()) free_from = std::max(free_from, hard[h].second);
  }
}

const std::vector<SafeInterval>& ReservationTable::intervals(int cell) {
  if (!built_[cell]) build(cell);
  return intervals_[cell];
}

int ReservationTable::holding_time(int cell) const {
  int last = 0;
  for (const Range& r : hard_[cell]) last = std::max(last, r.second);
  return last;
}

bool ReservationTable::contains_move(const std::vector<Move>& moves, int from, int arrival) {
  for (const Move& m : moves) {
    if (m.first == from && m.second == arrival) return true;
  }
  return false;
}

bool ReservationTable::hard_edge_blocked(int from, int to, int arrival) const {
  return contains_move(hard_moves_[to], from, arrival);
}

bool ReservationTable::soft_edge_used(int from, int to, int arrival) const {
  return contains_move(soft_moves_[to], from, arrival);
}

}  // namespace pbs
