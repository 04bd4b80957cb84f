// `pdma powerflow`: islanded power flow of a case (secondary or primary mode). Parses arguments only.
#include <iostream>
#include <string>

#include "command.hpp"
#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/power_flow.hpp"
#include "pdma/microgrid/report.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::powerflow_cmd {

struct Args {
  std::string case_file;
  std::string mode;
  bool json = false, csv = false;
  double tolerance = 1e-10;
  int max_iterations = 30;
};

void run(const Args& a) {
  using namespace pdma::microgrid;
  const Case c = load_case(a.case_file);
  PowerFlowOptions opt;
  opt.mode = a.mode.empty() ? (c.control == ControlMode::Primary ? PowerFlowMode::Primary : PowerFlowMode::Secondary)
                            : parse_power_flow_mode(a.mode);
  opt.tolerance = a.tolerance;
  opt.max_iterations = a.max_iterations;
  const PowerFlowResult r = solve_power_flow(c, opt);
  if (a.json) std::cout << power_flow_json(c, r).dump(2) << '\n';
  else if (a.csv) write_power_flow_csv(std::cout, c, r);
  else write_power_flow_text(std::cout, c, r);
  if (!r.converged) {
    std::cerr << "pdma powerflow: " << c.source << ": " << r.message << '\n';
    pdma::cli::set_exit_code(1);
  }
}

const pdma::cli::Registration reg{"powerflow", [](CLI::App& app) {
  auto args = std::make_shared<Args>();
  auto* sub = app.add_subcommand("powerflow", "Islanded power flow of a microgrid case (paper Section III-A)");
  sub->add_option("--case", args->case_file, "Case file (JSON, docs/cases.md)")->required();
  sub->add_option("--mode", args->mode, "secondary (omega = omega_ref, DG buses at V_ref) or primary (droop); "
                                        "default: the case's \"control\"")
      ->check(CLI::IsMember({"secondary", "primary"}));
  auto* j = sub->add_flag("--json", args->json, "Print the result as JSON");
  sub->add_flag("--csv", args->csv, "Print one CSV row per bus")->excludes(j);
  sub->add_option("--tolerance", args->tolerance, "Newton tolerance on the largest mismatch [p.u.]")
      ->check(CLI::PositiveNumber);
  sub->add_option("--max-iterations", args->max_iterations, "Newton iteration cap")->check(CLI::Range(1, 1000));
  sub->callback([args] { run(*args); });
}};

}  // namespace pdma::cli::powerflow_cmd
