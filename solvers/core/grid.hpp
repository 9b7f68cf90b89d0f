// Grid: a 4-connected MovingAI grid map with precomputed free neighbours per cell.
#pragma once

#include <string>
#include <vector>

namespace mapf {

// A rectangular grid of free and blocked cells. Cell id = y * width + x, where x is the
// column and y the row, (0, 0) the top-left cell.
class Grid {
 public:
  // `free_cells[id]` is true where the cell is passable; its size must be width * height.
  Grid(int width, int height, std::vector<bool> free_cells, std::string name = "");

  int width() const { return width_; }
  int height() const { return height_; }
  int size() const { return width_ * height_; }
  // Number of passable cells.
  int num_free() const { return num_free_; }
  // The map's name (file stem when loaded from a file; may be empty).
  const std::string& name() const { return name_; }

  // True for an id inside the grid whose cell is passable; false otherwise (no throw).
  bool is_free(int id) const;
  // True when (x, y) lies inside the grid (free or not).
  bool contains(int x, int y) const;

  int id(int x, int y) const { return y * width_ + x; }
  int x(int id) const { return id % width_; }
  int y(int id) const { return id / width_; }

  // Free 4-neighbours of a free cell, in the fixed order up, right, down, left
  // (empty for blocked cells). Precomputed, so cheap to call in inner loops.
  const std::vector<int>& neighbors(int id) const { return neighbors_[id]; }

  // True when a and b are equal or 4-adjacent (no check of freeness).
  bool adjacent_or_same(int a, int b) const;

 private:
  int width_;
  int height_;
  int num_free_;
  std::string name_;
  std::vector<bool> free_;
  std::vector<std::vector<int>> neighbors_;
};

}  // namespace mapf
