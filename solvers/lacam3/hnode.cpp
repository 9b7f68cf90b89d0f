// HNode: priorities, agent order and the lazy breadth-first constraint tree.
#include "hnode.hpp"

#include <algorithm>
#include <numeric>

namespace lacam3 {

bool HNodeById::operator()(const HNode* a, const HNode* b) const { return a->id < b->id; }

HNode::HNode(mapf::Config config_in, long id_in, const mapf::DistanceTable& distances,
             HNode* parent_in, int g_in, int h_in)
    : config(std::move(config_in)),
      id(id_in),
      parent(parent_in),
      g(g_in),
      h(h_in),
      f(g_in + h_in),
      depth(parent_in == nullptr ? 0 : parent_in->depth + 1),
      priorities(config.size(), 0.0f),
      order(config.size(), 0) {
  tree_.push_back({0, 0});
  if (parent != nullptr) {
    neighbors.insert(parent);
    parent->neighbors.insert(this);
  }
  set_priorities(distances);
}

// Start node: far agents first. Later nodes: agents away from their goal gain one
// each step (PIBT's elapsed time); an agent at its goal drops back to its fraction.
void HNode::set_priorities(const mapf::DistanceTable& distances) {
  const int n = static_cast<int>(config.size());
  for (int i = 0; i < n; ++i) {
    const int dist = distances.get(i, config[i]);
    if (parent == nullptr) {
      priorities[i] = static_cast<float>(dist) / 10000.0f;
    } else if (dist != 0) {
      priorities[i] = parent->priorities[i] + 1.0f;
    } else {
      const float before = parent->priorities[i];
      priorities[i] = before - static_cast<float>(static_cast<int>(before));
    }
  }
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return priorities[a] > priorities[b]; });
}

int HNode::candidate(const mapf::Grid& grid, int agent, int slot) const {
  const std::vector<int>& around = grid.neighbors(config[agent]);
  return slot < static_cast<int>(around.size()) ? around[slot] : config[agent];
}

bool HNode::next_constraint(const mapf::Grid& grid, std::mt19937& rng, LNode& out) {
  if (next_ >= tree_.size()) {
    std::vector<TreeEntry>().swap(tree_);
    return false;
  }
  const std::size_t index = next_++;
  std::vector<int>& slots = out.where;  // slots root-ward first, turned into cells below
  slots.clear();
  for (std::size_t e = index; e != 0; e = tree_[e].parent) slots.push_back(tree_[e].slot);
  std::reverse(slots.begin(), slots.end());
  out.who.assign(order.begin(), order.begin() + slots.size());
  for (std::size_t d = 0; d < slots.size(); ++d) slots[d] = candidate(grid, out.who[d], slots[d]);
  // Past kMaxTreeSize (hours of search) the tree stops growing rather than overflow.
  if (out.depth() < static_cast<int>(config.size()) && tree_.size() + 5 < kMaxTreeSize) {
    const int agent = order[out.depth()];
    std::vector<uint32_t> order_of_slots(grid.neighbors(config[agent]).size() + 1);
    std::iota(order_of_slots.begin(), order_of_slots.end(), 0u);
    std::shuffle(order_of_slots.begin(), order_of_slots.end(), rng);
    for (uint32_t slot : order_of_slots) tree_.push_back({static_cast<uint32_t>(index), slot});
  }
  return true;
}

}  // namespace lacam3
