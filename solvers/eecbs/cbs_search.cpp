// CbsSearch implementation: root, child generation, bypassing and the EES main loop.
#include "cbs_search.hpp"

#include <algorithm>

#include "conflict_detection.hpp"
#include "pairwise_heuristic.hpp"
#include "vertex_cover.hpp"

namespace eecbs {

CbsSearch::CbsSearch(const Problem& problem, const SearchSettings& settings,
                     const mapf::Deadline& deadline)
    : problem_(&problem),
      settings_(settings),
      deadline_(&deadline),
      context_(problem, settings_, deadline),
      mdds_(context_),
      classifier_(context_, mdds_),
      pairwise_(std::make_unique<PairwiseHeuristic>(context_)),
      model_(settings.learned_cost_to_go),
      queues_(settings.suboptimality) {}

CbsSearch::~CbsSearch() = default;

HLNode* CbsSearch::store(std::unique_ptr<HLNode> node) {
  node->id = next_id_++;
  ++hl_generated_;
  nodes_.push_back(std::move(node));
  return nodes_.back().get();
}

bool CbsSearch::generate_root() {
  auto root = std::make_unique<HLNode>();
  const int n = problem_->num_agents();
  for (int a = 0; a < n; ++a) {
    mapf::PathResult res = context_.plan(*root, a, 0, settings_.suboptimality);
    if (res.timed_out || res.path.empty()) return false;
    root->paths.push_back({a, std::move(res.path), res.lower_bound});
    const NewPath& stored = root->paths.back();
    context_.set_path(a, &stored.path, stored.lower_bound);
    root->g += stored.lower_bound;
    root->soc += static_cast<int>(stored.path.size()) - 1;
  }
  std::vector<int> all(n);
  for (int a = 0; a < n; ++a) all[a] = a;
  find_conflicts(*root, all);
  quick_heuristics(*root);
  root_ = store(std::move(root));
  queues_.push(root_);
  return true;
}

std::vector<int> CbsSearch::agents_to_replan(const std::vector<Constraint>& constraints) const {
  const Constraint& c = constraints.front();
  if (c.type != ConstraintType::LeqLength) return {c.agent};
  std::vector<int> agents;
  for (int b = 0; b < problem_->num_agents(); ++b) {
    if (b == c.agent) continue;
    const mapf::Path& p = context_.path(b);
    bool hits = p.back() == c.cell;
    for (int t = c.t_min; t < static_cast<int>(p.size()) && !hits; ++t) hits = p[t] == c.cell;
    if (hits) agents.push_back(b);
  }
  return agents;
}

void CbsSearch::find_conflicts(HLNode& node, const std::vector<int>& replanned) {
  const int n = problem_->num_agents();
  std::vector<char> is_new(n, 0);
  for (int a : replanned) is_new[a] = 1;
  if (node.parent != nullptr) {
    for (const auto* from : {&node.parent->conflicts, &node.parent->unknown}) {
      auto& to = from == &node.parent->conflicts ? node.conflicts : node.unknown;
      for (const auto& c : *from) {
        if (!is_new[c->a1] && !is_new[c->a2]) to.push_back(c);
      }
    }
  }
  std::vector<char> done(n, 0);
  for (int a : replanned) {
    for (int b = 0; b < n; ++b) {
      if (b == a || done[b]) continue;
      find_pair_conflicts(a, context_.path(a), b, context_.path(b), settings_.target_reasoning,
                          node.unknown);
    }
    done[a] = 1;
  }
}

void CbsSearch::quick_heuristics(HLNode& node) {
  if (node.parent != nullptr) node.h = std::max(0, node.parent->f() - node.g);
  node.distance_to_go =
      count_conflicting_pairs(node.conflicts, node.unknown, problem_->num_agents());
  if (node.parent != nullptr) {
    model_.estimate(node);
  } else {
    node.cost_to_go = std::max(0, node.f() - node.soc);
  }
}

bool CbsSearch::generate_child(HLNode& child, HLNode& parent) {
  child.parent = &parent;
  child.depth = parent.depth + 1;
  child.g = parent.g;
  child.soc = parent.soc;
  const std::vector<int> agents = agents_to_replan(child.constraints);
  for (int a : agents) {
    const int old_lb = context_.lower_bound(a);
    const int old_cost = static_cast<int>(context_.path(a).size()) - 1;
    mapf::PathResult res = context_.plan(child, a, old_lb, settings_.suboptimality);
    if (res.timed_out || res.path.empty()) return false;
    child.paths.push_back({a, std::move(res.path), std::max(old_lb, res.lower_bound)});
    const NewPath& stored = child.paths.back();
    child.g += stored.lower_bound - old_lb;
    child.soc += static_cast<int>(stored.path.size()) - 1 - old_cost;
    context_.set_path(a, &stored.path, stored.lower_bound);
  }
  find_conflicts(child, agents);
  quick_heuristics(child);
  return true;
}

bool CbsSearch::compute_heuristic(HLNode& node) {
  node.h_computed = true;
  int h = 0;
  switch (settings_.heuristic) {
    case AdmissibleHeuristic::Zero:
      break;
    case AdmissibleHeuristic::Cardinal: {
      classifier_.classify(node);
      const int n = problem_->num_agents();
      std::vector<int> graph(n * n, 0);
      for (const auto& c : node.conflicts) {
        if (c->priority == Priority::Cardinal)
          graph[c->a1 * n + c->a2] = graph[c->a2 * n + c->a1] = 1;
      }
      h = weighted_vertex_cover(graph, n);
      break;
    }
    case AdmissibleHeuristic::Wdg:
      h = pairwise_->value(node);
      if (h < 0) return false;
      break;
  }
  node.h = std::max(node.h, h);
  node.cost_to_go = std::max(node.cost_to_go, node.f() - node.soc);
  return true;
}

ConflictPtr CbsSearch::choose_conflict(const HLNode& node) const {
  const auto& list = node.conflicts.empty() ? node.unknown : node.conflicts;
  ConflictPtr best = list.front();
  for (const auto& c : list) {
    if (prefer(*c, *best)) best = c;
  }
  return best;
}

void CbsSearch::adopt(HLNode& node, HLNode& child, const std::vector<int>& parent_lbs) {
  for (auto& fresh : child.paths) {
    auto it = std::find_if(node.paths.begin(), node.paths.end(),
                           [&](const NewPath& p) { return p.agent == fresh.agent; });
    if (it == node.paths.end()) {
      node.paths.push_back({fresh.agent, std::move(fresh.path), parent_lbs[fresh.agent]});
      it = std::prev(node.paths.end());
    } else {
      it->path = std::move(fresh.path);
    }
    context_.set_path(it->agent, &it->path, it->lower_bound);
  }
  node.soc = child.soc;
  node.cost_to_go = child.cost_to_go;
  node.distance_to_go = child.distance_to_go;
  node.conflicts = std::move(child.conflicts);
  node.unknown = std::move(child.unknown);
  node.chosen = nullptr;
}

// Splits the node on its chosen conflict. With bypassing, a child that keeps the cost
// within bound and has fewer conflicting pairs replaces the node's paths instead
// (returns true); otherwise the feasible children go to the queues.
bool CbsSearch::try_bypass(HLNode& node) {
  const bool allow_bypass = settings_.bypass && node.chosen_from != ChosenFrom::Cleanup;
  node.chosen = choose_conflict(node);
  std::unique_ptr<HLNode> child[2] = {std::make_unique<HLNode>(), std::make_unique<HLNode>()};
  child[0]->constraints = node.chosen->constraints1;
  child[1]->constraints = node.chosen->constraints2;
  const auto saved_paths = context_.path_pointers();
  const auto saved_lbs = context_.lower_bounds();
  bool solved[2] = {false, false};
  const double w = settings_.suboptimality;
  for (int i = 0; i < 2; ++i) {
    if (i > 0) context_.restore(saved_paths, saved_lbs);
    solved[i] = generate_child(*child[i], node);
    if (context_.timed_out) return false;
    if (!solved[i] || !allow_bypass || (i == 1 && !solved[0])) continue;
    if (child[i]->soc > w * lower_bound_ || child[i]->distance_to_go >= node.distance_to_go)
      continue;
    bool within = true;
    for (const auto& p : child[i]->paths) {
      within = within && static_cast<int>(p.path.size()) - 1 <= w * saved_lbs[p.agent];
    }
    if (!within) continue;
    context_.restore(saved_paths, saved_lbs);
    adopt(node, *child[i], saved_lbs);
    return true;
  }
  for (int i = 0; i < 2; ++i) {
    if (!solved[i]) continue;
    HLNode* stored = store(std::move(child[i]));
    node.children.push_back(stored);
    queues_.push(stored);
  }
  return false;
}

bool CbsSearch::expand(HLNode& node) {
  classifier_.classify(node);
  if (context_.timed_out) return false;
  ++hl_expanded_;
  while (try_bypass(node)) {
    // A bypass keeps soc <= w * lower bound, so a conflict-free result is a solution.
    if (node.conflict_free()) return true;
    classifier_.classify(node);
    if (context_.timed_out) return false;
  }
  model_.learn(node);
  return false;
}

SearchOutcome CbsSearch::finish(Outcome outcome, const HLNode* goal) {
  SearchOutcome out;
  out.outcome = outcome;
  out.hl_expanded = hl_expanded_;
  out.hl_generated = hl_generated_;
  out.ll_expanded = context_.ll_expanded + pairwise_->ll_expanded;
  out.ll_searches = context_.ll_searches;
  out.pair_searches = pairwise_->pair_searches;
  int lb = lower_bound_;
  if (!queues_.empty()) lb = std::max(lb, queues_.min_f());
  out.lower_bound = lb;
  if (root_ != nullptr) {
    for (const auto& p : root_->paths) {
      out.root_lengths.push_back(static_cast<int>(p.path.size()) - 1);
      out.root_cost += out.root_lengths.back();
    }
  }
  if (goal != nullptr) {
    context_.load(*goal);
    for (int a = 0; a < problem_->num_agents(); ++a) out.paths.push_back(context_.path(a));
    out.cost = goal->soc;
    out.lower_bound = std::min(out.lower_bound, goal->soc);
  }
  return out;
}

SearchOutcome CbsSearch::run() {
  if (!generate_root()) {
    return finish(context_.timed_out ? Outcome::Timeout : Outcome::NoSolution, nullptr);
  }
  while (!queues_.empty()) {
    if (deadline_->expired()) return finish(Outcome::Timeout, nullptr);
    HLNode* node = queues_.select(lower_bound_);
    context_.load(*node);
    if (node->conflict_free()) return finish(Outcome::Solved, node);
    if (settings_.node_limit >= 0 && hl_expanded_ > settings_.node_limit) {
      queues_.push(node);
      return finish(Outcome::NodeLimit, nullptr);
    }
    if ((node == root_ || node->chosen_from == ChosenFrom::Cleanup) && !node->h_computed) {
      const bool alive = compute_heuristic(*node);
      if (context_.timed_out) return finish(Outcome::Timeout, nullptr);
      if (alive) queues_.push(node);
      continue;
    }
    if (expand(*node)) return finish(Outcome::Solved, node);
    if (context_.timed_out) return finish(Outcome::Timeout, nullptr);
  }
  return finish(Outcome::NoSolution, nullptr);
}

}  // namespace eecbs
