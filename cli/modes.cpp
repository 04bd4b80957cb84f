// `pdma modes`: small-signal analysis of a case at its power-flow steady state, optionally a root locus and a
// figure. Parses arguments only.
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/format.hpp"
#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/modal.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/microgrid/report.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::modes_cmd {

struct Args {
  std::string case_file, mode, sweep, plot, inverter, steady_state;
  bool json = false, csv = false;
  double from = 0.5, to = 2.0;
  int steps = 16, rows = 40, top = 3;
};

void run(const Args& a) {
  using namespace pdma::microgrid;
  const Case c = a.inverter.empty() ? load_case(a.case_file)
                                    : with_inverter_model(load_case(a.case_file), parse_inverter_model(a.inverter));
  const ControlMode mode = a.mode.empty() ? c.control : parse_control_mode(a.mode);
  SweepOptions so;
  if (!a.sweep.empty()) {
    so.parameter = parse_sweep_parameter(a.sweep);
    so.from = a.from;
    so.to = a.to;
    so.steps = a.steps;
    so.mode = mode;
    so.validate();
  }
  OperatingPoint op = operating_point(c, mode);
  if (!op.ok()) {
    std::cerr << "pdma modes: " << c.source << ": no steady state (" << op.equilibrium.message << ")\n";
    pdma::cli::set_exit_code(1);
    return;
  }
  if (!a.steady_state.empty()) {
    std::ofstream out(a.steady_state);
    if (!out) throw pdma::InputError("--steady-state " + a.steady_state + ": cannot write the file");
    write_steady_state_csv(out, *op.model, op.equilibrium.x);
  }
  ModalAnalysis ma(*op.model, op.equilibrium.x);
  ma.compute();
  std::vector<SweepPoint> pts;
  if (!a.sweep.empty()) pts = sweep_modes(c, so);
  if (a.json) {
    nlohmann::json j = modes_report_json(c, mode, op, ma, a.top);
    if (!a.sweep.empty()) j["sweep"] = sweep_json(so, pts);
    std::cout << j.dump(2) << '\n';
  } else if (a.csv) {
    if (a.sweep.empty()) write_modes_csv(std::cout, ma, a.top);
    else write_sweep_csv(std::cout, pts);
  } else {
    std::cout << "modes: case " << c.name << ", " << to_string(mode) << " control, inverter "
              << (all_inverters(c, InverterModel::Pogaku)         ? "pogaku"
                  : all_inverters(c, InverterModel::BusRegulated) ? "bus-regulated"
                                                                  : "mixed")
              << "; x0 scaled residual " << op.equilibrium.residual << " (power-flow state "
              << op.equilibrium.residual_initial << ", " << op.equilibrium.iterations << " Newton steps"
              << (op.equilibrium.continuation_steps > 0
                      ? ", " + std::to_string(op.equilibrium.continuation_steps) + " pseudo-transient steps"
                      : std::string())
              << "); removed (frozen) states:";
    for (const std::string& s : ma.removed_state_names()) std::cout << ' ' << s;
    std::cout << '\n';
    write_modes_text(std::cout, ma, a.rows, a.top);
    if (!a.sweep.empty()) {
      std::cout << "\nsweep of " << a.sweep << " x [" << so.from << ", " << so.to << "], " << so.steps << " steps:\n";
      std::cout << "   factor   largest real part [1/s]\n" << std::setprecision(6);
      for (const SweepPoint& p : pts) {
        std::cout << "  " << p.factor << "   ";
        if (p.ok) std::cout << p.max_real << (p.max_real < 0 ? "" : "  (unstable)") << '\n';
        else std::cout << "failed: " << p.message << '\n';
      }
    }
  }
  if (!a.plot.empty()) {
    const std::string title =
        c.name + ", " + to_string(mode) + " control" +
        (a.sweep.empty() ? std::string()
                         : ", " + a.sweep + " x " + pdma::format_general(so.from) + ".." + pdma::format_general(so.to));
    plot_modes(a.plot, ma, pts, title);
    std::cout.flush();
    std::cerr << "wrote " << a.plot << " (data: .dat, script: .gp next to it)\n";
  }
}

const pdma::cli::Registration reg{"modes", [](CLI::App& app) {
  auto args = std::make_shared<Args>();
  auto* sub = app.add_subcommand("modes", "Small-signal analysis: eigenvalues, damping, participation, root locus");
  sub->add_option("--case", args->case_file, "Case file (JSON, docs/cases.md)")->required();
  sub->add_option("--mode", args->mode, "secondary or primary control; default: the case's \"control\"")
      ->check(CLI::IsMember({"secondary", "primary"}));
  sub->add_option("--inverter", args->inverter, "Inverter model of every DG: pogaku|bus-regulated (default: the case's)")
      ->check(CLI::IsMember({"pogaku", "bus-regulated"}));
  auto* j = sub->add_flag("--json", args->json, "Print every mode (and the sweep) as JSON");
  sub->add_flag("--csv", args->csv, "Print every mode as CSV (with --sweep: the root locus)")->excludes(j);
  sub->add_option("--sweep", args->sweep, "Scale one parameter: mp, nq, omega_c, load, CP, C_omega, Cv")
      ->check(CLI::IsMember({"mp", "nq", "omega_c", "load", "CP", "C_omega", "Cv"}));
  sub->add_option("--from", args->from, "First scale factor of the sweep")->check(CLI::PositiveNumber);
  sub->add_option("--to", args->to, "Last scale factor of the sweep")->check(CLI::PositiveNumber);
  sub->add_option("--steps", args->steps, "Number of sweep points")->check(CLI::Range(2, 1000));
  sub->add_option("--rows", args->rows, "Modes shown in the text table (0 = all)")->check(CLI::NonNegativeNumber);
  sub->add_option("--top", args->top, "Participating states listed per mode")->check(CLI::Range(1, 20));
  sub->add_option("--plot", args->plot, "Write a PNG of the eigenvalues (and root locus) with gnuplot");
  sub->add_option("--steady-state", args->steady_state, "Write the steady state (node V, theta; DG P, Q, set points) as CSV");
  sub->callback([args] { run(*args); });
}};

}  // namespace pdma::cli::modes_cmd
