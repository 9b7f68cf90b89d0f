// PbsSearch: Priority-Based Search — depth-first search over priority orderings.
#pragma once

#include <deque>
#include <string>
#include <vector>

#include "deadline.hpp"
#include "distance_table.hpp"
#include "instance.hpp"
#include "pbs_node.hpp"
#include "priority_graph.hpp"
#include "result.hpp"
#include "sipp.hpp"

namespace pbs {

struct PbsSettings {
  double time_limit = 60.0;                    // CPU seconds, checked in the high and the low level
  int makespan_limit = 1000;                   // no path may reach beyond this timestep
  unsigned seed = 0;                           // low-level tie-breaking among equally good nodes
  SippRules low_level = SippRules::Reference;  // how the low level weighs waiting
};

// PBS (Ma et al., AAAI 2019): the root plans every agent alone; each expansion takes a
// collision, makes one child per way of ordering the two agents and replans, in
// topological order, every agent below the new edge that collides with a higher one.
// Children whose replanning fails are pruned; the cheaper child is explored first. The
// search is incomplete: an exhausted stack is reported as no_solution.
class PbsSearch {
 public:
  PbsSearch(const mapf::Instance& instance, const PbsSettings& settings);

  mapf::SolverResult solve();

 private:
  enum class Outcome { Ok, Failed, Timeout };

  Outcome generate_root();
  Outcome generate_child(int parent, int low, int high, int& child);
  Outcome replan(PbsNode& node, int agent, const std::vector<char>& higher);
  void collect_new_conflicts(PbsNode& node, int agent, const std::vector<char>& higher,
                             const std::vector<char>& queued, std::vector<int>& lower_hits);
  void restore(int index);
  void push_children(int first, int second);
  mapf::SolverResult result(mapf::Status status, const std::string& message) const;

  const mapf::Instance* instance_;
  PbsSettings settings_;
  mapf::Deadline deadline_;
  mapf::DistanceTable distances_;
  Sipp sipp_;
  PriorityGraph graph_;
  std::deque<PbsNode> nodes_;
  std::vector<int> stack_;
  // The current paths of the node being worked on (pointing into nodes' new_paths).
  std::vector<const mapf::Path*> paths_;
  std::string failure_;  // why the root could not be built
  long expanded_ = 0;
  long generated_ = 0;
  long low_level_searches_ = 0;
};

}  // namespace pbs
