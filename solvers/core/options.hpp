// Command-line options: the contract's common flags plus solver-specific ones.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace mapf {

// The flags every solver takes (solvers/README.md).
struct CommonOptions {
  std::string map;
  std::string scen;
  std::string output;
  int agents = 0;
  double time_limit = 60.0;
  int makespan_limit = 1000;
  unsigned seed = 0;
};

// Bad command line (unknown flag, missing or malformed value). run_solver turns it into
// a message on stderr and exit code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses `--name VALUE`, `--name=VALUE` and bare `--flag`. Names are given without the
// leading dashes ("suboptimality"); a leading "--" is tolerated. Required common flags:
// --map, --scen, --agents, --output; defaults: --time-limit 60, --makespan-limit 1000,
// --seed 0.
class ArgParser {
 public:
  explicit ArgParser(std::string program);

  void add_double(const std::string& name, double default_value, const std::string& help);
  void add_int(const std::string& name, int default_value, const std::string& help);
  void add_flag(const std::string& name, bool default_value, const std::string& help);
  void add_string(const std::string& name, const std::string& default_value,
                  const std::string& help);

  // Throws UsageError on any bad input. After "--help"/"-h" it returns early with
  // help_requested() true (the returned options are then incomplete).
  CommonOptions parse(int argc, char** argv);

  double get_double(const std::string& name) const;
  int get_int(const std::string& name) const;
  bool get_flag(const std::string& name) const;
  std::string get_string(const std::string& name) const;

  bool help_requested() const { return help_requested_; }
  std::string usage() const;

 private:
  enum class Kind { Double, Int, Flag, String };
  struct Option {
    Kind kind;
    std::string value;
    std::string help;
    bool seen = false;
  };

  void add(const std::string& name, Kind kind, const std::string& default_value,
           const std::string& help);
  const Option& find(const std::string& name, Kind kind) const;
  void set_value(const std::string& name, Option& option, const std::string& value);
  CommonOptions common_options() const;

  std::string program_;
  std::map<std::string, Option> options_;
  std::vector<std::string> order_;
  bool help_requested_ = false;
};

}  // namespace mapf
