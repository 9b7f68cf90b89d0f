// ConflictClassifier: cardinality via MDDs, then corridor / rectangle / target reasoning.
#pragma once

#include "hl_node.hpp"
#include "mdd_cache.hpp"
#include "search_context.hpp"

namespace eecbs {

class ConflictClassifier {
 public:
  ConflictClassifier(SearchContext& context, MddCache& mdds) : context_(&context), mdds_(&mdds) {}

  // Moves node.unknown into node.conflicts, classified and replaced by symmetry
  // conflicts where found, keeping the most preferred conflict per agent pair.
  // The context must be loaded with the node.
  void classify(HLNode& node);

 private:
  Priority cardinality(const Conflict& conflict, const HLNode& node);
  ConflictPtr reason(const ConflictPtr& conflict, const HLNode& node, Priority priority);

  SearchContext* context_;
  MddCache* mdds_;
};

// Keeps only the most preferred conflict of each agent pair.
void keep_best_per_pair(std::vector<ConflictPtr>& conflicts, int num_agents);

}  // namespace eecbs
