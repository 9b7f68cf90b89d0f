// pbs: the Priority-Based Search solver binary (contract in solvers/README.md).
#include <string>

#include "options.hpp"
#include "pbs_search.hpp"
#include "solver_main.hpp"

namespace {

pbs::SippRules low_level(const mapf::ArgParser& parser) {
  const std::string rules = parser.get_string("low-level");
  if (rules == "reference") return pbs::SippRules::Reference;
  if (rules == "exact") return pbs::SippRules::Exact;
  throw mapf::UsageError("--low-level must be reference or exact");
}

}  // namespace

int main(int argc, char** argv) {
  auto declare = [](mapf::ArgParser& parser) {
    parser.add_string("low-level", "reference",
                      "SIPP's rules for waiting: reference (J. Li's PBS) or exact");
  };
  auto solve = [](const mapf::Instance& instance, const mapf::CommonOptions& options,
                  const mapf::ArgParser& parser) {
    pbs::PbsSettings settings;
    settings.time_limit = options.time_limit;
    settings.makespan_limit = options.makespan_limit;
    settings.seed = options.seed;
    settings.low_level = low_level(parser);
    pbs::PbsSearch search(instance, settings);
    return search.solve();
  };
  auto check = [](const mapf::CommonOptions&, const mapf::ArgParser& parser) { low_level(parser); };
  return mapf::run_solver(argc, argv, "pbs", declare, solve, check);
}
