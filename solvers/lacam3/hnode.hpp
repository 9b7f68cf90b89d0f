// HNode: a high-level node of LaCAM, one configuration with its constraint tree.
#pragma once

#include <cstdint>
#include <random>
#include <set>
#include <vector>

#include "distance_table.hpp"
#include "grid.hpp"
#include "lnode.hpp"
#include "paths.hpp"

namespace lacam3 {

class HNode;

// Orders neighbours by creation number, so iteration never depends on addresses.
struct HNodeById {
  bool operator()(const HNode* a, const HNode* b) const;
};

class HNode {
 public:
  // `id` is a creation counter; `parent` may be null (the start node).
  HNode(mapf::Config config, long id, const mapf::DistanceTable& distances, HNode* parent, int g,
        int h);

  // Next constraint of the breadth-first tree, growing it lazily by one level of the
  // agent `order[depth]`. False when the tree is exhausted (its memory is then freed).
  bool next_constraint(const mapf::Grid& grid, std::mt19937& rng, LNode& out);

  void set_g(int value) {
    g = value;
    f = g + h;
  }

  const mapf::Config config;
  const long id;
  HNode* parent;
  std::set<HNode*, HNodeById> neighbors;
  int g;
  const int h;
  int f;
  // Fewest timesteps from the start known for this configuration.
  int depth;
  // PIBT priorities and the agent order they induce (highest priority first).
  std::vector<float> priorities;
  std::vector<int> order;

 private:
  void set_priorities(const mapf::DistanceTable& distances);

  // Candidate cells of an agent: its free neighbours, then its own cell.
  int candidate(const mapf::Grid& grid, int agent, int slot) const;

  // The constraint tree in breadth-first order, so the queue is a cursor into it. An
  // entry at depth d fixes agent order[d - 1] to its candidate number `slot`; its
  // ancestors fix the others. Packed in 32 bits: trees reach tens of millions of
  // entries in a 20 s run.
  struct TreeEntry {
    uint32_t parent : 29;  // index of the parent entry (the root is its own parent)
    uint32_t slot : 3;
  };
  static constexpr std::size_t kMaxTreeSize = std::size_t{1} << 29;
  std::vector<TreeEntry> tree_;
  std::size_t next_ = 0;
};

}  // namespace lacam3
