// `pdma simulate`: a time-domain PDMA run of a case (and a scenario) into a run file, with its summary JSON next to
// it. Parses arguments and prints; the work is pdma::simulation::simulate().
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/format.hpp"
#include "pdma/core/signals.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/simulation/simulate.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::simulate_cmd {

namespace fs = std::filesystem;
namespace sim = pdma::simulation;

struct Args {
  std::string case_file, scenario, out, policy, model, from = "powerflow", mode, inverter;
  double until = 0.0;
  bool csv = false, nodes = false, quiet = false;
  std::optional<double> rtol, atol, max_step;
};

std::string set_text(const pdma::pinning::PinSet& s) {
  std::string t = "{";
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (i) t += ',';
    t += std::to_string(s[i] + 1);
  }
  t += '}';
  return t;
}

void print_report(const sim::SimulateReport& r) {
  const auto& st = r.result.stats;
  std::cout << "case " << r.case_name << ", " << pdma::microgrid::to_string(r.mode) << " control, policy "
            << sim::to_string(r.policy) << ": " << (r.interrupted ? "INTERRUPTED" : "complete")
            << " at t = " << pdma::format_printf("%.4g", r.simulated_s) << " s\n";
  std::cout << "  solver: " << st.steps << " steps, " << st.rhs_evals << " rhs, " << st.jac_evals << " Jacobians, "
            << st.lin_setups << " factorisations, " << r.result.segments << " segments; wall "
            << pdma::format_printf("%.3f", r.result.wall_time_s) << " s ("
            << pdma::format_printf("%.1f", r.result.wall_time_s > 0 ? r.simulated_s / r.result.wall_time_s : 0.0)
            << "x real time)\n";
  for (const auto& d : r.result.decisions)
    std::cout << "  decision t = " << pdma::format_printf("%.3f", d.time) << " s (in force "
              << pdma::format_printf("%.3f", d.effective_time) << " s): " << sim::to_string(d.policy) << " pins "
              << set_text(d.set) << ", rate " << pdma::format_printf("%.4f", d.rate) << " 1/s"
              << (d.feasible ? "" : " (BELOW rho*)") << ", " << pdma::format_printf("%.1f", d.latency_us) << " us\n";
  for (const auto& e : r.summary.events) {
    std::string kinds;
    for (const auto& k : e.kinds) {
      if (!kinds.empty()) kinds += '+';
      kinds += k;
    }
    std::cout << "  t = " << pdma::format_printf("%.3f", e.time) << " s " << (kinds.empty() ? "start" : kinds)
              << ": omega " << pdma::format_printf("%.6f", e.omega_nadir) << ".."
              << pdma::format_printf("%.6f", e.omega_peak) << ", settled omega "
              << (e.settling_omega ? pdma::format_printf("%.3f s", *e.settling_omega) : std::string("no")) << ", V "
              << (e.settling_v ? pdma::format_printf("%.3f s", *e.settling_v) : std::string("no"))
              << ", sharing spread " << pdma::format_printf("%.2e", e.sharing_spread) << ", rate "
              << pdma::format_printf("%.3f", e.rate_in_force) << " 1/s\n";
  }
  std::cout << "  run file " << r.run_path.string() << '\n';
  if (!r.summary_path.empty()) std::cout << "  summary  " << r.summary_path.string() << '\n';
  if (!r.csv_path.empty()) std::cout << "  csv      " << r.csv_path.string() << '\n';
}

void run(const Args& a) {
  sim::SimulateOptions o;
  o.case_path = a.case_file;
  if (!a.scenario.empty()) o.scenario_path = a.scenario;
  o.out = a.out;
  if (!a.policy.empty()) o.policy = sim::parse_policy_kind(a.policy);
  o.model_path = a.model;
  if (a.from == "powerflow") {
    o.start = sim::StartKind::power_flow;
  } else if (a.from == "zero") {
    o.start = sim::StartKind::zero;
  } else {
    o.start = sim::StartKind::state_file;
    o.state_file = a.from;
  }
  if (!a.mode.empty()) {
    try {
      o.mode = pdma::microgrid::parse_control_mode(a.mode);
    } catch (const std::invalid_argument&) {
      throw pdma::InputError("simulate: option '--mode': expected secondary or primary, got '" + a.mode + "'");
    }
  }
  if (!a.inverter.empty()) o.inverter = pdma::microgrid::parse_inverter_model(a.inverter);
  o.until = a.until;
  o.csv = a.csv;
  o.record_node_voltages = a.nodes;
  o.rtol = a.rtol;
  o.atol = a.atol;
  o.max_step = a.max_step;
  if (!a.quiet) o.log = [](const std::string& s) { std::cerr << "pdma simulate: " << s << '\n'; };
  pdma::StopOnSignals signals;  // SIGINT/SIGTERM: stop at the next output step, keep the file
  o.stop = signals.flag();
  try {
    const sim::SimulateReport r = sim::simulate(o);
    print_report(r);
    if (r.interrupted) {
      const int sig = signals.signal() > 0 ? signals.signal() : 2;
      std::cerr << "pdma simulate: stopped by signal " << sig << " at t = " << r.simulated_s << " s; "
                << r.run_path.string() << " is marked interrupted (restart from its state with --from "
                << r.run_path.string() << ")\n";
      pdma::cli::set_exit_code(128 + sig);
    }
  } catch (const sim::SolverError& e) {
    std::cerr << "pdma simulate: " << e.what() << "\n  the results up to t = " << e.time() << " s are kept in " << a.out
              << " (marked failed)\n";
    pdma::cli::set_exit_code(1);
  }
}

const pdma::cli::Registration reg{"simulate", [](CLI::App& app) {
  auto a = std::make_shared<Args>();
  auto* sub = app.add_subcommand("simulate", "Time-domain PDMA simulation of a case (and a scenario) into a run file");
  sub->add_option("--case", a->case_file, "Case file (cases/*.json)")->required();
  sub->add_option("--scenario", a->scenario, "Scenario file (cases/scenarios/*.json); none: no events");
  sub->add_option("--out", a->out, "Run file to write (HDF5); the summary goes to <out>.summary.json")->required();
  sub->add_option("--policy", a->policy, "Override the scenario's pinning policy: fixed|exact|ga|dnn|exact-stable");
  sub->add_option("--model", a->model, "dnn: model file (default: the scenario's policy.model)");
  sub->add_option("--from", a->from, "Initial state: powerflow (default), zero, or a run/state file (HDF5)");
  sub->add_option("--mode", a->mode, "Control mode: secondary|primary (default: the case's)");
  sub->add_option("--inverter", a->inverter, "Inverter model of every DG: pogaku|bus-regulated (default: the case's)")
      ->check(CLI::IsMember({"pogaku", "bus-regulated"}));
  sub->add_option("--until", a->until, "Stop at this time (s; default: the scenario's duration)");
  sub->add_flag("--csv", a->csv, "Also write the time series as <out>.csv");
  sub->add_flag("--node-voltages", a->nodes, "Record every node's voltage magnitude");
  sub->add_option("--rtol", a->rtol, "CVODE relative tolerance (default: the scenario's)");
  sub->add_option("--atol", a->atol, "CVODE absolute tolerance (default: the scenario's)");
  sub->add_option("--max-step", a->max_step, "Largest solver step in s (0 = no limit)");
  sub->add_flag("--quiet,-q", a->quiet, "No progress lines on stderr");
  sub->callback([a] { run(*a); });
}};

}  // namespace pdma::cli::simulate_cmd
