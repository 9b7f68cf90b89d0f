// PbsSearch: root construction, child generation by topological replanning, DFS loop.
#include "pbs_search.hpp"

#include <set>
#include <stdexcept>
#include <utility>

#include "path_conflict.hpp"

namespace pbs {

PbsSearch::PbsSearch(const mapf::Instance& instance, const PbsSettings& settings)
    : instance_(&instance),
      settings_(settings),
      deadline_(settings.time_limit),
      distances_(instance),
      sipp_(*instance.grid, distances_, deadline_, settings.seed, settings.makespan_limit,
            settings.low_level),
      graph_(instance.num_agents()) {}

mapf::SolverResult PbsSearch::solve() {
  const Outcome root = generate_root();
  if (root == Outcome::Timeout) return result(mapf::Status::Timeout, "time limit reached");
  if (root == Outcome::Failed) return result(mapf::Status::NoSolution, failure_);
  stack_.push_back(0);
  while (!stack_.empty()) {
    const int index = stack_.back();
    stack_.pop_back();
    restore(index);
    ++expanded_;
    if (nodes_[index].conflicts.empty()) return result(mapf::Status::Solved, "");
    if (deadline_.expired()) return result(mapf::Status::Timeout, "time limit reached");
    const AgentPair conflict = nodes_[index].conflicts.back();
    const std::vector<const mapf::Path*> saved = paths_;
    int first = -1;
    int second = -1;
    if (generate_child(index, conflict.first, conflict.second, first) == Outcome::Timeout) {
      return result(mapf::Status::Timeout, "time limit reached");
    }
    paths_ = saved;
    if (generate_child(index, conflict.second, conflict.first, second) == Outcome::Timeout) {
      return result(mapf::Status::Timeout, "time limit reached");
    }
    push_children(first, second);
    // Only nodes still on the stack need their conflicts; free the expanded node's list.
    std::vector<AgentPair>().swap(nodes_[index].conflicts);
  }
  return result(mapf::Status::NoSolution,
                "every priority ordering tried failed (PBS is incomplete; the instance may "
                "still be solvable)");
}

PbsSearch::Outcome PbsSearch::generate_root() {
  const int n = instance_->num_agents();
  nodes_.emplace_back();
  PbsNode& root = nodes_.back();
  paths_.assign(n, nullptr);
  const std::vector<char> nobody(n, 0);
  for (int agent = 0; agent < n; ++agent) {
    const Outcome outcome = replan(root, agent, nobody);
    if (outcome != Outcome::Ok) {
      const int start = instance_->starts[agent];
      if (distances_.get(agent, start) >= mapf::kInfinity) {
        failure_ = "agent " + std::to_string(agent) + " cannot reach its goal";
      } else {
        failure_ =
            "agent " + std::to_string(agent) + " cannot reach its goal within the makespan limit";
      }
      return outcome;
    }
  }
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      if (paths_conflict(*paths_[a], *paths_[b])) root.conflicts.emplace_back(a, b);
    }
  }
  ++generated_;
  return Outcome::Ok;
}

PbsSearch::Outcome PbsSearch::replan(PbsNode& node, int agent, const std::vector<char>& higher) {
  ReservationTable& table = sipp_.table();
  table.clear();
  for (int other = 0; other < instance_->num_agents(); ++other) {
    if (other == agent || paths_[other] == nullptr) continue;
    if (higher[other]) {
      table.add_hard_path(*paths_[other]);
    } else {
      table.add_soft_path(*paths_[other]);
    }
  }
  ++low_level_searches_;
  PlanResult plan = sipp_.plan(agent, instance_->starts[agent], instance_->goals[agent]);
  if (plan.outcome == PlanOutcome::Timeout) return Outcome::Timeout;
  if (plan.outcome == PlanOutcome::NoPath) return Outcome::Failed;
  const long old_cost = paths_[agent] ? static_cast<long>(paths_[agent]->size()) - 1 : 0;
  node.cost += static_cast<long>(plan.path.size()) - 1 - old_cost;
  node.new_paths.emplace_back(agent, std::move(plan.path));
  paths_[agent] = &node.new_paths.back().second;
  return Outcome::Ok;
}

PbsSearch::Outcome PbsSearch::generate_child(int parent, int low, int high, int& child) {
  const int n = instance_->num_agents();
  if (graph_.higher_than(high)[low] || graph_.higher_than(low)[high]) {
    throw std::logic_error("PBS branched on a conflict between already ordered agents");
  }
  nodes_.emplace_back();
  PbsNode& node = nodes_.back();
  node.parent = parent;
  node.low = low;
  node.high = high;
  node.cost = nodes_[parent].cost;
  node.conflicts = nodes_[parent].conflicts;
  graph_.add(low, high);

  const std::vector<int> rank = graph_.topological_ranks();
  std::set<std::pair<int, int>> queue;  // (rank, agent): higher-priority agents first
  std::vector<char> queued(n, 0);
  auto enqueue = [&](int agent) {
    if (queued[agent]) return;
    queued[agent] = 1;
    queue.emplace(rank[agent], agent);
  };
  enqueue(low);
  {
    // Collisions that the new edge turns into violations: below `low` vs above `high`.
    const std::vector<char> below = graph_.lower_than(low);
    std::vector<char> above = graph_.higher_than(high);
    above[high] = 1;
    for (const AgentPair& c : node.conflicts) {
      if (c.first == low || c.second == low) continue;
      if (below[c.first] && above[c.second]) enqueue(c.first);
      if (below[c.second] && above[c.first]) enqueue(c.second);
    }
  }

  Outcome outcome = Outcome::Ok;
  while (!queue.empty()) {
    const int agent = queue.begin()->second;
    queue.erase(queue.begin());
    queued[agent] = 0;
    const std::vector<char> higher = graph_.higher_than(agent);
    outcome = replan(node, agent, higher);
    if (outcome != Outcome::Ok) break;
    std::vector<int> lower_hits;
    collect_new_conflicts(node, agent, higher, queued, lower_hits);
    for (int other : lower_hits) enqueue(other);
  }
  graph_.remove(low, high);
  if (outcome != Outcome::Ok) {
    nodes_.pop_back();
    child = -1;
    return outcome;
  }
  ++generated_;
  child = static_cast<int>(nodes_.size()) - 1;
  return Outcome::Ok;
}

void PbsSearch::collect_new_conflicts(PbsNode& node, int agent, const std::vector<char>& higher,
                                      const std::vector<char>& queued,
                                      std::vector<int>& lower_hits) {
  std::vector<AgentPair>& conflicts = node.conflicts;
  std::size_t kept = 0;
  for (const AgentPair& c : conflicts) {
    if (c.first != agent && c.second != agent) conflicts[kept++] = c;
  }
  conflicts.resize(kept);
  const std::vector<char> lower = graph_.lower_than(agent);
  for (int other = 0; other < instance_->num_agents(); ++other) {
    // Higher agents were hard constraints; queued agents get fresh conflicts when replanned.
    if (other == agent || higher[other] || queued[other]) continue;
    if (!paths_conflict(*paths_[agent], *paths_[other])) continue;
    conflicts.emplace_back(agent, other);
    if (lower[other]) lower_hits.push_back(other);
  }
}

void PbsSearch::restore(int index) {
  paths_.assign(instance_->num_agents(), nullptr);
  graph_.clear();
  for (int i = index; i >= 0; i = nodes_[i].parent) {
    const PbsNode& node = nodes_[i];
    for (const auto& [agent, path] : node.new_paths) {
      if (paths_[agent] == nullptr) paths_[agent] = &path;
    }
    if (node.low >= 0) graph_.add(node.low, node.high);
  }
}

void PbsSearch::push_children(int first, int second) {
  // The stack's top is explored next: put the cheaper child there (ties: the second).
  if (first >= 0 && second >= 0) {
    if (nodes_[first].cost < nodes_[second].cost) std::swap(first, second);
    stack_.push_back(first);
    stack_.push_back(second);
  } else if (first >= 0) {
    stack_.push_back(first);
  } else if (second >= 0) {
    stack_.push_back(second);
  }
}

mapf::SolverResult PbsSearch::result(mapf::Status status, const std::string& message) const {
  mapf::SolverResult out;
  out.status = status;
  out.message = message;
  out.counters["high_level_expanded"] = expanded_;
  out.counters["high_level_generated"] = generated_;
  out.counters["low_level_expanded"] = sipp_.expanded();
  out.counters["low_level_searches"] = low_level_searches_;
  if (status == mapf::Status::Solved) {
    for (const mapf::Path* path : paths_) out.paths.push_back(*path);
  }
  return out;
}

}  // namespace pbs
