// MovingAI benchmark file readers: .map grids and .scen scenarios.
#pragma once

#include <istream>
#include <string>

#include "grid.hpp"
#include "instance.hpp"

namespace mapf {

// Reads a MovingAI .map file ('.'/'G' free; '@', 'O', 'T' and anything else blocked).
// Lenient with CRLF line ends and trailing spaces. Throws std::runtime_error with the
// path and the problem on a missing file or a malformed header/body.
Grid load_map(const std::string& path);

// Same as load_map, reading from a stream; `name` is used in messages and Grid::name().
Grid parse_map(std::istream& in, const std::string& name);

// Reads the first `num_agents` rows of a MovingAI .scen file (tab- or space-separated,
// "version" header optional). Throws std::runtime_error when the file is missing, a row
// is malformed, the file has fewer rows than `num_agents`, the scenario's width/height do
// not match the grid, a start or goal is outside the grid or blocked, or two agents share
// a start or a goal.
Instance load_scen(const Grid& grid, const std::string& path, int num_agents);

// Same as load_scen, reading from a stream; `name` is used in messages.
Instance parse_scen(const Grid& grid, std::istream& in, const std::string& name, int num_agents);

}  // namespace mapf
