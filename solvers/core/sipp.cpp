// Sipp: A* over (cell, safe interval) states with Pareto dominance on (arrival, conflicts).
#include "sipp.hpp"

#include <algorithm>

namespace pbs {

namespace {
// Reading the CPU clock costs about a system call; check it every this many expansions.
constexpr long kDeadlineCheckPeriod = 256;
}  // namespace

Sipp::Sipp(const mapf::Grid& grid, const mapf::DistanceTable& distances,
           const mapf::Deadline& deadline, unsigned seed, int max_timestep, SippRules rules)
    : grid_(&grid),
      distances_(&distances),
      deadline_(&deadline),
      max_timestep_(max_timestep),
      rules_(rules),
      table_(grid.size()),
      rng_(seed),
      kept_(grid.size()) {}

bool Sipp::Worse::operator()(int a, int b) const {
  const Node& x = (*nodes)[a];
  const Node& y = (*nodes)[b];
  if (x.f != y.f) return x.f > y.f;
  if (x.conflicts != y.conflicts) return x.conflicts > y.conflicts;
  if (x.arrival != y.arrival) return x.arrival < y.arrival;
  return x.tie > y.tie;
}

void Sipp::reset() {
  nodes_.clear();
  open_.clear();
  for (int cell : kept_cells_) kept_[cell].clear();
  kept_cells_.clear();
}

int Sipp::lingering(const SafeInterval& interval, int arrival, int next_arrival) {
  // Each extra timestep spent in a colliding run is one more collision.
  return interval.soft_collision ? std::max(next_arrival - arrival - 1, 0) : 0;
}

void Sipp::offer(const Node& node) {
  std::vector<std::vector<int>>& cell_kept = kept_[node.cell];
  if (cell_kept.empty()) {
    cell_kept.resize(table_.intervals(node.cell).size());
    kept_cells_.push_back(node.cell);
  }
  // Exact: an earlier arrival can wait for the later one, collecting collisions in a soft
  // run. Reference: that waiting is not counted.
  const bool soft =
      rules_ == SippRules::Exact && table_.intervals(node.cell)[node.interval].soft_collision;
  auto at_least_as_good = [soft](const Node& a, const Node& b) {
    if (a.arrival > b.arrival) return false;
    const int waiting = soft ? b.arrival - a.arrival : 0;
    return a.conflicts + waiting <= b.conflicts;
  };
  std::vector<int>& kept = cell_kept[node.interval];
  for (int other : kept) {
    if (at_least_as_good(nodes_[other], node)) return;
  }
  std::size_t remaining = 0;
  for (int other : kept) {
    if (at_least_as_good(node, nodes_[other])) {
      nodes_[other].dead = true;
    } else {
      kept[remaining++] = other;
    }
  }
  kept.resize(remaining);
  nodes_.push_back(node);
  nodes_.back().tie = static_cast<std::uint32_t>(rng_());
  nodes_.back().dead = false;
  const int index = static_cast<int>(nodes_.size()) - 1;
  kept.push_back(index);
  open_.push_back(index);
  std::push_heap(open_.begin(), open_.end(), Worse{&nodes_});
}

PlanResult Sipp::plan(int agent, int start, int goal) {
  reset();
  PlanResult result;
  const std::vector<SafeInterval>& first = table_.intervals(start);
  if (first.empty() || first.front().low > 0) return result;
  const int holding = table_.holding_time(goal);
  if (holding > max_timestep_) return result;
  const int h = distances_->get(agent, start);
  if (h >= mapf::kInfinity) return result;
  offer({start, 0, 0, std::max(h, holding), first.front().soft_collision ? 1 : 0, -1, 0, false});
  long since_check = 0;
  while (!open_.empty()) {
    std::pop_heap(open_.begin(), open_.end(), Worse{&nodes_});
    const int index = open_.back();
    open_.pop_back();
    if (nodes_[index].dead) continue;
    ++expanded_;
    if (++since_check >= kDeadlineCheckPeriod) {
      since_check = 0;
      if (deadline_->expired()) {
        result.outcome = PlanOutcome::Timeout;
        return result;
      }
    }
    if (nodes_[index].cell == goal && nodes_[index].arrival >= holding) {
      result.outcome = PlanOutcome::Found;
      result.path = extract(index);
      return result;
    }
    expand(index, agent);
  }
  return result;
}

void Sipp::expand(int index, int agent) {
  const int cell = nodes_[index].cell;
  for (int next : grid_->neighbors(cell)) {
    if (distances_->get(agent, next) >= mapf::kInfinity) continue;
    generate_moves(index, agent, next);
  }
  generate_wait(index, agent);
}

void Sipp::generate_moves(int index, int agent, int next_cell) {
  const Node node = nodes_[index];
  const SafeInterval here = table_.intervals(node.cell)[node.interval];
  // Departures happen inside the current interval: arrivals lie in [arrival + 1, high].
  const int latest = std::min(here.high, max_timestep_);
  const int h = distances_->get(agent, next_cell);
  const std::vector<SafeInterval>& there = table_.intervals(next_cell);
  auto make = [&](int interval, int arrival, bool swap_collision) {
    const int conflicts = node.conflicts + lingering(here, node.arrival, arrival) +
                          (there[interval].soft_collision ? 1 : 0) + (swap_collision ? 1 : 0);
    offer(
        {next_cell, interval, arrival, std::max(node.f, arrival + h), conflicts, index, 0, false});
  };
  for (int j = 0; j < static_cast<int>(there.size()); ++j) {
    const SafeInterval& target = there[j];
    if (target.high <= node.arrival + 1) continue;
    if (target.low > latest) break;
    const int end = std::min(target.high - 1, latest);  // last admissible arrival
    int arrival = std::max(node.arrival + 1, target.low);
    while (arrival <= end && table_.hard_edge_blocked(node.cell, next_cell, arrival)) ++arrival;
    if (arrival > end) continue;
    if (!table_.soft_edge_used(node.cell, next_cell, arrival)) {
      make(j, arrival, false);
      continue;
    }
    make(j, arrival, true);
    // Also the earliest arrival in this interval that avoids the soft swap.
    for (int later = arrival + 1; later <= end; ++later) {
      if (table_.hard_edge_blocked(node.cell, next_cell, later)) continue;
      if (table_.soft_edge_used(node.cell, next_cell, later)) continue;
      make(j, later, false);
      break;
    }
  }
}

void Sipp::generate_wait(int index, int agent) {
  const Node node = nodes_[index];
  const std::vector<SafeInterval>& here = table_.intervals(node.cell);
  const int next = node.interval + 1;
  if (next >= static_cast<int>(here.size())) return;
  const SafeInterval& following = here[next];
  // Only a contiguous interval can be reached by waiting (no hard block in between).
  if (following.low != here[node.interval].high || following.low > max_timestep_) return;
  const int h = distances_->get(agent, node.cell);
  const int conflicts = node.conflicts +
                        lingering(here[node.interval], node.arrival, following.low) +
                        (following.soft_collision ? 1 : 0);
  const int f = rules_ == SippRules::Reference ? node.f + following.low - node.arrival
                                               : std::max(node.f, following.low + h);
  offer({node.cell, next, following.low, f, conflicts, index, 0, false});
}

mapf::Path Sipp::extract(int index) const {
  const int length = nodes_[index].arrival + 1;
  mapf::Path path(length);
  int upto = length;  // fill timesteps [node.arrival, upto) with the node's cell
  for (int i = index; i >= 0; i = nodes_[i].parent) {
    for (int t = nodes_[i].arrival; t < upto; ++t) path[t] = nodes_[i].cell;
    upto = nodes_[i].arrival;
  }
  return path;
}

}  // namespace pbs
