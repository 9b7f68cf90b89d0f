// Pibt: priority inheritance with backtracking plus the swap operation of LaCAM*.
#include "pibt.hpp"

#include <algorithm>

namespace lacam3 {

Pibt::Pibt(const mapf::Instance& instance, const mapf::DistanceTable& distances, unsigned seed,
           bool use_swap, const Scatter* scatter)
    : instance_(instance),
      distances_(distances),
      scatter_(scatter),
      rng_(seed),
      use_swap_(use_swap),
      occupied_now_(instance.grid->size(), kNone),
      occupied_next_(instance.grid->size(), kNone),
      candidates_(instance.num_agents()),
      tie_breakers_(instance.grid->size(), 0.0f) {}

bool Pibt::generate(const mapf::Config& from, mapf::Config& to, const std::vector<int>& order) {
  bool ok = reserve_constraints(from, to);
  if (ok) {
    for (int agent : order) {
      if (to[agent] == kNone && !plan(agent, from, to)) {
        ok = false;
        break;
      }
    }
  }
  clear_reservations(from, to);
  return ok;
}

// Marks current cells and the constrained next cells; rejects vertex or swap conflicts
// among the constraints themselves.
bool Pibt::reserve_constraints(const mapf::Config& from, const mapf::Config& to) {
  const int n = instance_.num_agents();
  for (int i = 0; i < n; ++i) occupied_now_[from[i]] = i;
  for (int i = 0; i < n; ++i) {
    if (to[i] == kNone) continue;
    if (occupied_next_[to[i]] != kNone) return false;
    const int j = occupied_now_[to[i]];
    if (j != kNone && j != i && to[j] == from[i]) return false;
    occupied_next_[to[i]] = i;
  }
  return true;
}

void Pibt::clear_reservations(const mapf::Config& from, const mapf::Config& to) {
  const int n = instance_.num_agents();
  for (int i = 0; i < n; ++i) {
    occupied_now_[from[i]] = kNone;
    if (to[i] != kNone) occupied_next_[to[i]] = kNone;
  }
}

// Fills candidates_[agent] with the neighbours and the current cell, best first:
// the SUO hint, then distance to goal with a random tie-break. Returns their count.
int Pibt::sort_candidates(int agent, const mapf::Config& from) {
  const int here = from[agent];
  const std::vector<int>& around = instance_.grid->neighbors(here);
  const int count = static_cast<int>(around.size()) + 1;
  std::array<int, 5>& cands = candidates_[agent];
  for (int k = 0; k + 1 < count; ++k) {
    cands[k] = around[k];
    tie_breakers_[around[k]] = tie_dist_(rng_);
  }
  cands[count - 1] = here;
  const int hint = scatter_ == nullptr ? kNone : scatter_->next_cell(agent, here);
  std::sort(cands.begin(), cands.begin() + count, [&](int a, int b) {
    if (a == hint) return b != hint;
    if (b == hint) return false;
    return distances_.get(agent, a) + tie_breakers_[a] <
           distances_.get(agent, b) + tie_breakers_[b];
  });
  return count;
}

bool Pibt::plan(int agent, const mapf::Config& from, mapf::Config& to) {
  const int here = from[agent];
  const int count = sort_candidates(agent, from);
  std::array<int, 5>& cands = candidates_[agent];
  const int partner = use_swap_ ? swap_partner(agent, from, to) : kNone;
  // A required swap: back away (worst cell first) and pull the partner behind.
  if (partner != kNone) std::reverse(cands.begin(), cands.begin() + count);

  for (int k = 0; k < count; ++k) {
    const int cell = cands[k];
    if (occupied_next_[cell] != kNone) continue;
    const int occupant = occupied_now_[cell];
    if (occupant != kNone && to[occupant] == here) continue;  // would swap
    occupied_next_[cell] = agent;
    to[agent] = cell;
    if (occupant != kNone && cell != here && to[occupant] == kNone && !plan(occupant, from, to)) {
      continue;  // the pushed agent could not move away
    }
    if (k == 0 && partner != kNone && to[partner] == kNone && occupied_next_[here] == kNone) {
      occupied_next_[here] = partner;
      to[partner] = here;
    }
    return true;
  }
  occupied_next_[here] = agent;
  to[agent] = here;
  return false;
}

// The agent to pull along when a swap is needed: the occupant of the best cell when the
// two must pass each other and can, or (clearing) a neighbour the agent should lead.
int Pibt::swap_partner(int agent, const mapf::Config& from, const mapf::Config& to) const {
  const int here = from[agent];
  const int best = candidates_[agent][0];
  const int blocker = occupied_now_[best];
  if (blocker != kNone && blocker != agent && to[blocker] == kNone &&
      swap_required(agent, blocker, here, from[blocker]) && swap_possible(from[blocker], here)) {
    return blocker;
  }
  if (best == here) return kNone;
  for (int cell : instance_.grid->neighbors(here)) {
    const int other = occupied_now_[cell];
    if (other != kNone && from[other] != best && swap_required(other, agent, here, best) &&
        swap_possible(best, here)) {
      return other;
    }
  }
  return kNone;
}

int Pibt::open_exits(int cell, int came_from, int& last) const {
  int exits = 0;
  for (int next : instance_.grid->neighbors(cell)) {
    if (next == came_from) continue;
    const int parked = occupied_now_[next];
    const bool dead_end_at_goal = instance_.grid->neighbors(next).size() == 1 && parked != kNone &&
                                  instance_.goals[parked] == next;
    if (dead_end_at_goal) continue;
    ++exits;
    last = next;
  }
  return exits;
}

// Walks the corridor ahead of the puller while it leads the pusher toward its goal; a
// swap is required when no side cell lets them pass and both gain from exchanging.
bool Pibt::swap_required(int pusher, int puller, int pusher_cell, int puller_cell) const {
  int back = pusher_cell;
  int front = puller_cell;
  while (distances_.get(pusher, front) < distances_.get(pusher, back)) {
    int next = kNone;
    const int exits = open_exits(front, back, next);
    if (exits >= 2) return false;
    if (exits == 0) break;
    back = front;
    front = next;
  }
  const bool puller_gains = distances_.get(puller, back) < distances_.get(puller, front);
  const bool pusher_gains = distances_.get(pusher, back) == 0 ||
                            distances_.get(pusher, front) < distances_.get(pusher, back);
  return puller_gains && pusher_gains;
}

// Simulates the puller backing away from the pusher until a branching cell appears.
bool Pibt::swap_possible(int pusher_cell, int puller_cell) const {
  int back = pusher_cell;
  int front = puller_cell;
  while (front != pusher_cell) {
    int next = kNone;
    const int exits = open_exits(front, back, next);
    if (exits >= 2) return true;
    if (exits == 0) return false;
    back = front;
    front = next;
  }
  return false;
}

}  // namespace lacam3
