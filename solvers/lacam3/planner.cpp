// Planner: the LaCAM* search loop, rewiring, and refinement hand-off.
#include "planner.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <deque>
#include <unordered_map>

#include "refiner.hpp"

namespace lacam3 {

Planner::Planner(const mapf::Instance& instance, const mapf::DistanceTable& distances,
                 const PlannerOptions& options, const mapf::Deadline& deadline)
    : instance_(instance),
      distances_(distances),
      options_(options),
      deadline_(deadline),
      rng_(options.seed) {}

Planner::~Planner() {
  cancel_refiners_ = true;
  for (auto& job : refiners_) job.wait();
}

void Planner::prepare() {
  if (options_.scatter) {
    scatter_ = std::make_unique<Scatter>(instance_, distances_, options_.scatter_margin,
                                         options_.seed + 3);
    // SUO may use at most half of the remaining budget.
    scatter_->build(deadline_, deadline_.elapsed() + deadline_.remaining() / 2.0);
  }
  const int runs = std::max(1, options_.pibt_runs);
  for (int k = 0; k < runs; ++k) {
    pibts_.push_back(std::make_unique<Pibt>(instance_, distances_, options_.seed + k, options_.swap,
                                            scatter_.get()));
  }
  if (options_.threads > 1 && runs > 1) {
    pool_ = std::make_unique<WorkerPool>(std::min(options_.threads, runs));
  }
}

SearchOutcome Planner::solve() {
  prepare();
  start_ = create_node(instance_.starts, nullptr);
  open_.push_front(start_);
  while (!open_.empty() && !deadline_.expired() && !improvement_over()) {
    if (!step()) break;
  }
  finish_refiners();
  return outcome();
}

bool Planner::improvement_over() const {
  if (goal_ == nullptr || options_.improve_time < 0.0) return false;
  return deadline_.elapsed() >= first_solution_seconds_ + options_.improve_time;
}

// Usually the front of OPEN (depth first); after a solution sometimes a random open node.
HNode* Planner::pick_node() {
  if (goal_ != nullptr && unit_(rng_) < options_.jump_probability) {
    std::uniform_int_distribution<std::size_t> any(0, open_.size() - 1);
    return open_[any(rng_)];
  }
  return open_.front();
}

// Removes the node from OPEN when it is the front; a random pick simply stays put.
void Planner::drop(HNode* node) {
  if (open_.front() == node) open_.pop_front();
}

bool Planner::step() {
  ++counters_.iterations;
  poll_refiners();
  HNode* node = pick_node();
  if (goal_ != nullptr && node->f >= goal_->f) {  // cannot lead to a better solution
    drop(node);
    return true;
  }
  if (goal_ == nullptr && node->config == instance_.goals) {
    on_first_solution(node);
    return options_.improve_time != 0.0;
  }
  if (node->depth >= options_.makespan_limit) {
    depth_pruned_ = true;
    drop(node);
    return true;
  }
  LNode constraint;
  if (!node->next_constraint(*instance_.grid, rng_, constraint)) {
    drop(node);
    return true;
  }
  ++counters_.constraints;
  mapf::Config next;
  if (!generate(*node, constraint, next)) return true;
  if (HNode* known = find(next)) {
    ++counters_.known_reached;
    rewrite(node, known);
    if (unit_(rng_) >= options_.restart_probability) {
      open_.push_front(known);
    } else {
      ++counters_.restarts;
      open_.push_front(start_);
    }
  } else {
    open_.push_front(create_node(next, node));
  }
  after_goal_update();
  return true;
}

void Planner::on_first_solution(HNode* node) {
  goal_ = node;
  first_solution_seconds_ = deadline_.elapsed();
  last_goal_g_ = node->g;
  counters_.initial_loss = node->g;
  if (options_.improve_time == 0.0 || options_.refiners <= 0) return;
  if (options_.threads > 1) {
    for (int k = 0; k < options_.refiners; ++k) launch_refiner();
  } else {
    refine_inline();
  }
}

// Counts solution improvements; single-threaded refiners run after each of them.
void Planner::after_goal_update() {
  if (goal_ == nullptr || goal_->g >= last_goal_g_) return;
  last_goal_g_ = goal_->g;
  ++counters_.goal_updates;
  if (options_.threads <= 1 && options_.refiners > 0) refine_inline();
}

HNode* Planner::find(const mapf::Config& config) const {
  auto it = explored_.find(&config);
  return it == explored_.end() ? nullptr : it->second;
}

HNode* Planner::create_node(const mapf::Config& config, HNode* parent) {
  const int g = parent == nullptr ? 0 : parent->g + edge_cost(instance_, parent->config, config);
  const int h = heuristic(distances_, config);
  nodes_.push_back(
      std::make_unique<HNode>(config, static_cast<long>(nodes_.size()), distances_, parent, g, h));
  HNode* node = nodes_.back().get();
  explored_.emplace(&node->config, node);
  if (closest_ == nullptr || h < closest_->h) closest_ = node;
  return node;
}

// Runs the PIBT generators under the constraint and keeps the successor of least f.
bool Planner::generate(const HNode& node, const LNode& constraint, mapf::Config& out) {
  const int runs = static_cast<int>(pibts_.size());
  std::vector<mapf::Config> candidates(runs, mapf::Config(instance_.num_agents(), kNone));
  std::vector<int> scores(runs, INT_MAX);
  auto run = [&](int k) {
    mapf::Config& candidate = candidates[k];
    for (int d = 0; d < constraint.depth(); ++d) candidate[constraint.who[d]] = constraint.where[d];
    if (pibts_[k]->generate(node.config, candidate, node.order)) {
      scores[k] = edge_cost(instance_, node.config, candidate) + heuristic(distances_, candidate);
    }
  };
  if (pool_) {
    pool_->run(runs, run);
  } else {
    for (int k = 0; k < runs; ++k) run(k);
  }
  counters_.pibt_calls += runs;
  const auto best = std::min_element(scores.begin(), scores.end()) - scores.begin();
  if (scores[best] == INT_MAX) {
    ++counters_.pibt_failures;
    return false;
  }
  out = std::move(candidates[best]);
  return true;
}

// Links the two configurations and propagates cheaper costs-to-come (Dijkstra with a
// FIFO queue, enough for LaCAM*'s monotone updates); improved nodes that might beat the
// current solution are reopened.
void Planner::rewrite(HNode* from, HNode* to) {
  from->neighbors.insert(to);
  to->neighbors.insert(from);
  to->depth = std::min(to->depth, from->depth + 1);
  std::deque<HNode*> queue{from};
  while (!queue.empty()) {
    HNode* current = queue.front();
    queue.pop_front();
    for (HNode* next : current->neighbors) {
      const int g = current->g + edge_cost(instance_, current->config, next->config);
      if (g >= next->g) continue;
      next->set_g(g);
      next->parent = current;
      queue.push_back(next);
      if (goal_ != nullptr && next->f < goal_->f) open_.push_front(next);
    }
  }
}

Plan Planner::backtrack(const HNode* node) const {
  Plan plan;
  for (const HNode* h = node; h != nullptr; h = h->parent) plan.push_back(h->config);
  std::reverse(plan.begin(), plan.end());
  return plan;
}

// The plan of fewest timesteps from the start to `node` over the known transitions (each
// valid both ways): the parents follow the least loss, which can take more timesteps
// than the node's depth, past a makespan limit that a shorter known plan keeps.
Plan Planner::fewest_steps(const HNode* node) const {
  std::unordered_map<const HNode*, const HNode*> previous{{start_, nullptr}};
  std::deque<const HNode*> queue{start_};
  while (!queue.empty() && previous.count(node) == 0) {
    const HNode* current = queue.front();
    queue.pop_front();
    for (const HNode* next : current->neighbors) {
      if (previous.emplace(next, current).second) queue.push_back(next);
    }
  }
  Plan plan;
  for (const HNode* h = node; h != nullptr; h = previous.at(h)) plan.push_back(h->config);
  std::reverse(plan.begin(), plan.end());
  return plan;
}

// Threads a refined plan through the search graph, creating the configurations it adds.
void Planner::apply_plan(const Plan& plan) {
  if (plan.empty() || plan.front() != instance_.starts) return;
  ++counters_.refinements;
  HNode* from = start_;
  for (std::size_t t = 1; t < plan.size(); ++t) {
    HNode* to = find(plan[t]);
    if (to != nullptr) {
      rewrite(from, to);
    } else {
      to = create_node(plan[t], from);
      open_.push_front(to);
    }
    from = to;
  }
}

bool Planner::refiners_should_stop() const {
  return cancel_refiners_ || deadline_.expired() || improvement_over();
}

void Planner::refine_inline() {
  for (int k = 0; k < options_.refiners && !refiners_should_stop(); ++k) {
    const unsigned seed = options_.seed + 1000 + refiner_seed_++;
    apply_plan(refine(instance_, distances_, backtrack(goal_), seed,
                      [this] { return refiners_should_stop(); }));
  }
  last_goal_g_ = goal_->g;
}

void Planner::launch_refiner() {
  const unsigned seed = options_.seed + 1000 + refiner_seed_++;
  refiners_.push_back(std::async(std::launch::async, [this, seed, plan = backtrack(goal_)] {
    return refine(instance_, distances_, plan, seed, [this] { return refiners_should_stop(); });
  }));
}

// Applies finished refinements and restarts each worker from the current best solution.
void Planner::poll_refiners() {
  for (auto it = refiners_.begin(); it != refiners_.end();) {
    if (it->wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
      ++it;
      continue;
    }
    apply_plan(it->get());
    it = refiners_.erase(it);
    if (!refiners_should_stop()) launch_refiner();
  }
}

void Planner::finish_refiners() {
  cancel_refiners_ = true;
  for (auto& job : refiners_) apply_plan(job.get());
  refiners_.clear();
}

SearchOutcome Planner::outcome() const {
  SearchOutcome out;
  out.exhausted = open_.empty();
  out.depth_pruned = depth_pruned_;
  out.first_solution_seconds = first_solution_seconds_;
  if (goal_ != nullptr) {
    out.solution = backtrack(goal_);
    if (static_cast<int>(out.solution.size()) - 1 > options_.makespan_limit) {
      out.solution = fewest_steps(goal_);
    }
  } else if (closest_ != nullptr) {
    out.closest = backtrack(closest_);
  }
  out.counters = {
      {"high_level_expanded", counters_.iterations},
      {"high_level_generated", static_cast<long>(nodes_.size())},
      {"low_level_expanded", counters_.constraints},
      {"pibt_calls", counters_.pibt_calls},
      {"pibt_failures", counters_.pibt_failures},
      {"known_configs_reached", counters_.known_reached},
      {"restarts", counters_.restarts},
      {"solution_updates", counters_.goal_updates},
      {"refinements_applied", counters_.refinements},
      {"initial_loss", counters_.initial_loss},
      {"final_loss", goal_ == nullptr ? -1L : static_cast<long>(goal_->g)},
      {"search_exhausted", open_.empty() ? 1L : 0L},
  };
  return out;
}

}  // namespace lacam3
