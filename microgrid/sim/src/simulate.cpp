// simulate(): case + scenario -> operating point -> MicrogridPlant -> run_simulation -> run file + summary.
#include "pdma/simulation/simulate.hpp"

#include <stdexcept>

namespace pdma::simulation {

std::string_view to_string(StartKind k) noexcept {
  switch (k) {
    case StartKind::power_flow: return "powerflow";
    case StartKind::zero: return "zero";
    case StartKind::state_file: return "file";
  }
  return "?";
}

void SimulateOptions::validate() const { throw std::logic_error("pdma::simulation::SimulateOptions::validate: not implemented yet"); }

SimulateReport simulate(const SimulateOptions&) {
  throw std::logic_error("pdma::simulation::simulate: not implemented yet");
}

std::filesystem::path sibling_path(const std::filesystem::path& run, std::string_view suffix) {
  std::filesystem::path p = run;
  p.replace_extension();
  p += std::string(suffix);
  return p;
}

DnnFunction make_dnn_function(const infer::Model&, int, const infer::DecideOptions&) {
  throw std::logic_error("pdma::simulation::make_dnn_function: not implemented yet");
}

}  // namespace pdma::simulation
