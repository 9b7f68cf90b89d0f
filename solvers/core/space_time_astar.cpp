// SpaceTimeAStar implementation: lazy-deletion heaps, f buckets to maintain FOCAL.
#include "space_time_astar.hpp"

#include <algorithm>
#include <cstdlib>
#include <queue>

namespace mapf {

namespace {

uint32_t mix(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

int manhattan(const Grid& grid, int a, int b) {
  return std::abs(grid.x(a) - grid.x(b)) + std::abs(grid.y(a) - grid.y(b));
}

}  // namespace

bool SpaceTimeAStar::FocalWorse::operator()(const FocalEntry& a, const FocalEntry& b) const {
  if (a.conflicts != b.conflicts) return a.conflicts > b.conflicts;
  if (a.f != b.f) return a.f > b.f;
  if (a.h != b.h) return a.h > b.h;
  if (a.tie != b.tie) return a.tie > b.tie;
  return a.index > b.index;
}

void SpaceTimeAStar::reset() {
  nodes_.clear();
  index_of_.clear();
  focal_.clear();
  for (auto& bucket : buckets_) bucket.clear();
  std::fill(open_count_.begin(), open_count_.end(), 0);
  open_total_ = 0;
}

long long SpaceTimeAStar::key(int cell, int t, bool wait_at_goal) const {
  return (static_cast<long long>(t) * grid_->size() + cell) * 2 + (wait_at_goal ? 1 : 0);
}

void SpaceTimeAStar::add_to_focal(int index) {
  const Node& n = nodes_[index];
  focal_.push_back({n.conflicts, n.f(), n.h, n.tie, index, n.stamp});
  std::push_heap(focal_.begin(), focal_.end(), FocalWorse());
}

void SpaceTimeAStar::open_node(int index) {
  Node& n = nodes_[index];
  n.open = true;
  ++n.stamp;
  const int f = n.f();
  if (f >= static_cast<int>(buckets_.size())) {
    buckets_.resize(f + 1);
    open_count_.resize(f + 1, 0);
  }
  buckets_[f].push_back({index, n.stamp});
  ++open_count_[f];
  ++open_total_;
  if (f < min_f_) min_f_ = f;
  if (f <= focal_bound_) add_to_focal(index);
}

// Moves min f up to the smallest f among open nodes and admits to FOCAL the open nodes
// that the larger bound now covers.
void SpaceTimeAStar::raise_min_f(double w) {
  if (open_total_ == 0) return;
  int f = min_f_;
  while (open_count_[f] == 0) ++f;
  if (f == min_f_) return;
  const double old_bound = focal_bound_;
  min_f_ = f;
  focal_bound_ = w * min_f_;
  const int last =
      std::min<int>(static_cast<int>(buckets_.size()) - 1, static_cast<int>(focal_bound_));
  for (int b = std::max(f, static_cast<int>(old_bound) + 1); b <= last; ++b) {
    if (b <= old_bound) continue;
    for (const auto& entry : buckets_[b]) {
      const Node& n = nodes_[entry.index];
      if (n.open && n.stamp == entry.stamp) add_to_focal(entry.index);
    }
  }
}

Path SpaceTimeAStar::extract_path(int index) const {
  Path path;
  for (int i = index; i >= 0; i = nodes_[i].parent) path.push_back(nodes_[i].cell);
  std::reverse(path.begin(), path.end());
  return path;
}

PathResult SpaceTimeAStar::find_path(const AgentQuery& agent, const ConstraintTable& ct,
                                     const ConflictAvoidanceTable* avoid, int lower_bound, double w,
                                     const Deadline* deadline, uint32_t tie_seed) {
  PathResult result;
  reset();
  const std::vector<int>& dist = *agent.dist;
  if (ct.vertex_blocked(agent.start, 0) || dist[agent.start] >= kForever) {
    result.lower_bound = kForever;
    return result;
  }
  const int holding = ct.holding_time(agent.goal);
  const int length_max = ct.length_max();
  int static_t = ct.last_constrained_timestep() + 1;
  if (avoid != nullptr) static_t = std::max(static_t, avoid->last_timestep() + 1);
  lower_bound = std::max(lower_bound, holding);

  nodes_.push_back({agent.start, 0, 0, std::max(lower_bound, dist[agent.start]), 0, -1, false,
                    false, 0, mix(tie_seed)});
  index_of_[key(agent.start, 0, false)] = 0;
  min_f_ = nodes_[0].f();
  focal_bound_ = w * min_f_;
  open_node(0);

  long steps = 0;
  while (open_total_ > 0) {
    if (deadline != nullptr && (++steps & 127) == 0 && deadline->expired()) {
      result.timed_out = true;
      break;
    }
    raise_min_f(w);
    if (focal_.empty()) break;  // cannot happen: nodes with f = min f are in FOCAL
    std::pop_heap(focal_.begin(), focal_.end(), FocalWorse());
    const FocalEntry top = focal_.back();
    focal_.pop_back();
    Node& cur = nodes_[top.index];
    if (!cur.open || cur.stamp != top.stamp) continue;
    cur.open = false;
    --open_count_[cur.f()];
    --open_total_;
    ++result.expanded;
    if (cur.cell == agent.goal && !cur.wait_at_goal && cur.t >= holding) {
      result.path = extract_path(top.index);
      result.lower_bound = min_f_;
      return result;
    }
    if (cur.t >= length_max) continue;
    const Node snapshot = cur;  // nodes_ may reallocate below
    const auto& nbrs = grid_->neighbors(snapshot.cell);
    for (size_t k = 0; k <= nbrs.size(); ++k) {
      const int next = k < nbrs.size() ? nbrs[k] : snapshot.cell;
      int nt = snapshot.t + 1;
      if (nt > static_t) {
        if (next == snapshot.cell) continue;
        nt = snapshot.t;
      }
      if (ct.vertex_blocked(next, nt) || ct.edge_blocked(snapshot.cell, next, nt)) continue;
      const int ng = snapshot.g + 1;
      if (dist[next] >= kForever) continue;
      const int nh = std::max(lower_bound - ng, dist[next]);
      if (ng + nh > length_max) continue;
      const int nconf = snapshot.conflicts +
                        (avoid != nullptr ? avoid->conflicts_for_step(snapshot.cell, next, nt) : 0);
      const bool wag = next == agent.goal && snapshot.cell == agent.goal;
      const long long k2 = key(next, nt, wag);
      auto it = index_of_.find(k2);
      if (it == index_of_.end()) {
        const int idx = static_cast<int>(nodes_.size());
        nodes_.push_back({next, nt, ng, nh, nconf, top.index, wag, false, 0,
                          mix(tie_seed ^ mix(static_cast<uint32_t>(k2)))});
        index_of_.emplace(k2, idx);
        open_node(idx);
        continue;
      }
      Node& old = nodes_[it->second];
      if (old.f() < ng + nh || (old.f() == ng + nh && old.conflicts <= nconf)) continue;
      if (old.open) {
        --open_count_[old.f()];
        --open_total_;
      }
      old.g = ng;
      old.h = nh;
      old.conflicts = nconf;
      old.parent = top.index;
      open_node(it->second);
    }
  }
  result.lower_bound = result.timed_out ? min_f_ : kForever;
  return result;
}

int SpaceTimeAStar::travel_time(int start, int end, const ConstraintTable& ct, int upper_bound) {
  struct Entry {
    int f, g, cell, t;
    bool operator<(const Entry& o) const {
      if (f != o.f) return f > o.f;
      return g < o.g;
    }
  };
  if (ct.vertex_blocked(start, 0)) return kForever;
  const int static_t = ct.last_constrained_timestep() + 1;
  std::priority_queue<Entry> open;
  std::unordered_map<long long, int> best_g;
  open.push({manhattan(*grid_, start, end), 0, start, 0});
  best_g[key(start, 0, false)] = 0;
  while (!open.empty()) {
    const Entry cur = open.top();
    open.pop();
    if (best_g[key(cur.cell, cur.t, false)] < cur.g) continue;
    if (cur.cell == end) return cur.g;
    const auto& nbrs = grid_->neighbors(cur.cell);
    for (size_t k = 0; k <= nbrs.size(); ++k) {
      const int next = k < nbrs.size() ? nbrs[k] : cur.cell;
      int nt = cur.t + 1;
      if (nt > static_t) {
        if (next == cur.cell) continue;
        nt = cur.t;
      }
      if (ct.vertex_blocked(next, nt) || ct.edge_blocked(cur.cell, next, nt)) continue;
      const int ng = cur.g + 1;
      const int nf = ng + manhattan(*grid_, next, end);
      if (nf >= upper_bound) continue;
      auto [it, inserted] = best_g.try_emplace(key(next, nt, false), ng);
      if (!inserted) {
        if (it->second <= ng) continue;
        it->second = ng;
      }
      open.push({nf, ng, next, nt});
    }
  }
  return kForever;
}

}  // namespace mapf
