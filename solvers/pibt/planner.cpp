// PIBT planner: priorities, priority inheritance, and the step loop.
#include "planner.hpp"

#include <algorithm>
#include <string>
#include <tuple>

namespace mapf::pibt {

Planner::Planner(const Instance& instance, unsigned seed)
    : instance_(instance),
      distances_(instance),
      rng_(seed),
      agents_(instance.num_agents()),
      order_(instance.num_agents()),
      occupied_now_(instance.grid->size(), -1),
      occupied_next_(instance.grid->size(), -1) {
  for (int i = 0; i < instance.num_agents(); ++i) {
    Agent& agent = agents_[i];
    agent.now = instance.starts[i];
    agent.initial_distance = distances_.get(i, agent.now);
    agent.tie_breaker = static_cast<std::uint32_t>(rng_());
    occupied_now_[agent.now] = i;
    order_[i] = i;
  }
}

bool Planner::has_higher_priority(int a, int b) const {
  const Agent& x = agents_[a];
  const Agent& y = agents_[b];
  return std::tie(x.elapsed, x.initial_distance, x.tie_breaker, b) >
         std::tie(y.elapsed, y.initial_distance, y.tie_breaker, a);
}

int Planner::ordered_candidates(int agent, int (&cells)[5]) {
  struct Candidate {
    int distance;
    int occupied;  // prefer cells nobody stands on now, which need no pushing
    std::uint32_t random;
    int cell;
  };
  Candidate list[5];
  int count = 0;
  const int here = agents_[agent].now;
  for (int cell : instance_.grid->neighbors(here)) {
    list[count++] = Candidate{distances_.get(agent, cell), occupied_now_[cell] >= 0 ? 1 : 0,
                              static_cast<std::uint32_t>(rng_()), cell};
  }
  list[count++] =
      Candidate{distances_.get(agent, here), 1, static_cast<std::uint32_t>(rng_()), here};
  std::sort(list, list + count, [](const Candidate& a, const Candidate& b) {
    return std::tie(a.distance, a.occupied, a.random, a.cell) <
           std::tie(b.distance, b.occupied, b.random, b.cell);
  });
  for (int k = 0; k < count; ++k) cells[k] = list[k].cell;
  return count;
}

bool Planner::push(int agent, int parent) {
  int cells[5];
  const int count = ordered_candidates(agent, cells);
  const int parent_cell = parent >= 0 ? agents_[parent].now : -1;
  for (int k = 0; k < count; ++k) {
    const int cell = cells[k];
    if (occupied_next_[cell] >= 0 || cell == parent_cell) continue;
    occupied_next_[cell] = agent;
    agents_[agent].next = cell;
    const int occupant = occupied_now_[cell];
    if (occupant >= 0 && occupant != agent && agents_[occupant].next < 0 &&
        !push(occupant, agent)) {
      continue;  // the occupant stays (and now holds the cell); try the next candidate
    }
    return true;
  }
  const int here = agents_[agent].now;
  occupied_next_[here] = agent;
  agents_[agent].next = here;
  return false;
}

void Planner::decide_next_configuration() {
  std::sort(order_.begin(), order_.end(),
            [this](int a, int b) { return has_higher_priority(a, b); });
  for (int agent : order_) {
    if (agents_[agent].next < 0) push(agent, -1);
  }
}

bool Planner::apply_next_configuration() {
  for (const Agent& agent : agents_) {
    occupied_now_[agent.now] = -1;
    occupied_next_[agent.next] = -1;
  }
  bool all_at_goal = true;
  for (int i = 0; i < instance_.num_agents(); ++i) {
    Agent& agent = agents_[i];
    agent.now = agent.next;
    agent.next = -1;
    occupied_now_[agent.now] = i;
    const bool at_goal = agent.now == instance_.goals[i];
    agent.elapsed = at_goal ? 0 : agent.elapsed + 1;
    all_at_goal = all_at_goal && at_goal;
  }
  return all_at_goal;
}

Config Planner::current_configuration() const {
  Config config(agents_.size());
  for (std::size_t i = 0; i < agents_.size(); ++i) config[i] = agents_[i].now;
  return config;
}

SolverResult Planner::finish(Status status, const std::string& message,
                             const std::vector<Config>& configs) const {
  SolverResult result;
  result.status = status;
  result.message = message;
  result.counters["steps"] = steps_;
  if (status != Status::NoSolution) {
    result.paths = paths_from_configs(configs, instance_.num_agents());
  }
  return result;
}

SolverResult Planner::run(int makespan_limit, const Deadline& deadline) {
  std::vector<Config> configs{current_configuration()};
  for (int i = 0; i < instance_.num_agents(); ++i) {
    if (agents_[i].initial_distance >= kInfinity) {
      return finish(Status::NoSolution, "agent " + std::to_string(i) + " cannot reach its goal",
                    configs);
    }
  }
  if (instance_.starts == instance_.goals) return finish(Status::Solved, "", configs);
  while (true) {
    if (steps_ >= makespan_limit) {
      return finish(Status::MakespanLimit,
                    "not all agents at their goals after " + std::to_string(steps_) + " steps",
                    configs);
    }
    if (deadline.expired()) {
      return finish(Status::Timeout,
                    "CPU time limit reached after " + std::to_string(steps_) + " steps", configs);
    }
    decide_next_configuration();
    const bool all_at_goal = apply_next_configuration();
    ++steps_;
    configs.push_back(current_configuration());
    if (all_at_goal) return finish(Status::Solved, "", configs);
  }
}

}  // namespace mapf::pibt
