// CbsSearch: the CBS / EECBS high-level search over the constraint tree.
#pragma once

#include <memory>
#include <vector>

#include "conflict_classifier.hpp"
#include "cost_to_go_model.hpp"
#include "deadline.hpp"
#include "hl_node.hpp"
#include "mdd_cache.hpp"
#include "node_queues.hpp"
#include "problem.hpp"
#include "search_context.hpp"

namespace eecbs {

class PairwiseHeuristic;

// Explicit Estimation Search over CBS nodes with focal low-level searches. With
// suboptimality 1 it is optimal CBS; with w > 1 it returns a solution of cost at most
// w times the optimum. Bypassing, conflict prioritisation and symmetry reasoning are
// switched by the settings.
class CbsSearch {
 public:
  CbsSearch(const Problem& problem, const SearchSettings& settings, const mapf::Deadline& deadline);
  ~CbsSearch();
  CbsSearch(const CbsSearch&) = delete;
  CbsSearch& operator=(const CbsSearch&) = delete;

  SearchOutcome run();

 private:
  bool generate_root();
  bool generate_child(HLNode& child, HLNode& parent);
  std::vector<int> agents_to_replan(const std::vector<Constraint>& constraints) const;
  void find_conflicts(HLNode& node, const std::vector<int>& replanned);
  void quick_heuristics(HLNode& node);
  bool compute_heuristic(HLNode& node);
  ConflictPtr choose_conflict(const HLNode& node) const;
  bool expand(HLNode& node);  // true when bypassing solved the node
  bool try_bypass(HLNode& node);
  void adopt(HLNode& node, HLNode& child, const std::vector<int>& parent_lbs);
  HLNode* store(std::unique_ptr<HLNode> node);
  SearchOutcome finish(Outcome outcome, const HLNode* goal);

  const Problem* problem_;
  SearchSettings settings_;
  const mapf::Deadline* deadline_;
  SearchContext context_;
  MddCache mdds_;
  ConflictClassifier classifier_;
  std::unique_ptr<PairwiseHeuristic> pairwise_;
  CostToGoModel model_;
  EesQueues queues_;
  std::vector<std::unique_ptr<HLNode>> nodes_;
  HLNode* root_ = nullptr;
  int lower_bound_ = 0;
  long next_id_ = 0;
  long hl_expanded_ = 0;
  long hl_generated_ = 0;
};

}  // namespace eecbs
