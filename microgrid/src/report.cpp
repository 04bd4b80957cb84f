// Text / JSON / CSV reports and the gnuplot figure.
#include "pdma/microgrid/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "pdma/core/format.hpp"
#include "pdma/core/gnuplot.hpp"

namespace pdma::microgrid {

namespace {
constexpr double kDeg = 180.0 / std::numbers::pi;

}  // namespace

nlohmann::json power_flow_json(const Case& c, const PowerFlowResult& r) {
  nlohmann::json j;
  j["case"] = c.name;
  j["mode"] = to_string(r.mode);
  j["converged"] = r.converged;
  j["message"] = r.message;
  j["iterations"] = r.iterations;
  j["residual"] = r.residual;
  j["tolerance"] = r.tolerance;
  j["units"] = {{"power", "p.u. of " + format_general(c.base.S_VA, 10) + " VA"},
                {"voltage", "p.u. of " + format_general(c.base.V_V, 10) + " V"},
                {"frequency", "p.u. of " + format_general(c.base.f_Hz, 10) + " Hz"},
                {"angle", "deg"},
                {"sign", "P, Q per bus: load positive, generation negative"}};
  j["omega"] = r.omega;
  nlohmann::json buses = nlohmann::json::array();
  for (int i = 0; i < c.n_buses(); ++i)
    buses.push_back({{"bus", c.buses[static_cast<std::size_t>(i)].id}, {"V", r.V(i)}, {"theta_deg", r.theta(i) * kDeg},
                     {"P", r.P(i)}, {"Q", r.Q(i)}});
  j["buses"] = buses;
  nlohmann::json dgs = nlohmann::json::array();
  for (const DgFlow& d : r.dg)
    dgs.push_back({{"dg", d.id}, {"bus", c.buses[static_cast<std::size_t>(d.bus)].id}, {"omega_nl", d.omega_nl},
                   {"V_nl", d.V_nl}, {"P_G", d.P_G}, {"Q_G", d.Q_G}});
  j["dgs"] = dgs;
  j["totals"] = {{"P_generation", r.P_generation}, {"Q_generation", r.Q_generation}, {"P_load", r.P_demand},
                 {"Q_load", r.Q_demand}, {"P_loss_lines", r.P_loss_lines}, {"Q_loss_lines", r.Q_loss_lines},
                 {"P_loss_shunt_rN", r.P_loss_shunt}};
  return j;
}

void write_power_flow_text(std::ostream& os, const Case& c, const PowerFlowResult& r) {
  os << "power flow: case " << c.name << ", " << to_string(r.mode) << " mode: "
     << (r.converged ? "converged" : "NOT CONVERGED") << " in " << r.iterations << " iterations, residual "
     << std::scientific << std::setprecision(2) << r.residual << std::defaultfloat << " (" << r.message << ")\n";
  os << "omega = " << format_fixed(r.omega, 6) << " p.u.; p.u. of " << format_general(c.base.S_VA, 10) << " VA, "
     << format_general(c.base.V_V, 10) << " V, " << format_general(c.base.f_Hz, 10)
     << " Hz; P, Q: load positive, generation negative\n\n";
  os << "  bus        V   theta[deg]          P          Q\n";
  for (int i = 0; i < c.n_buses(); ++i) {
    char line[160];
    std::snprintf(line, sizeof line, "%5d %8.5f %12.4f %10.5f %10.5f\n", c.buses[static_cast<std::size_t>(i)].id, r.V(i),
                  r.theta(i) * kDeg, r.P(i), r.Q(i));
    os << line;
  }
  os << "\n   DG  bus   omega_nl       V_nl        P_G        Q_G\n";
  for (const DgFlow& d : r.dg) {
    char line[160];
    std::snprintf(line, sizeof line, "%5d %4d %10.6f %10.5f %10.5f %10.5f\n", d.id, c.buses[static_cast<std::size_t>(d.bus)].id,
                  d.omega_nl, d.V_nl, d.P_G, d.Q_G);
    os << line;
  }
  os << "\ngeneration " << format_fixed(r.P_generation, 5) << " + j" << format_fixed(r.Q_generation, 5) << ", load "
     << format_fixed(r.P_demand, 5) << " + j" << format_fixed(r.Q_demand, 5) << ", line losses "
     << format_fixed(r.P_loss_lines, 5) << " + j" << format_fixed(r.Q_loss_lines, 5) << ", rN shunts "
     << format_fixed(r.P_loss_shunt, 5) << "\n";
}

void write_power_flow_csv(std::ostream& os, const Case& c, const PowerFlowResult& r) {
  os << "# case " << c.name << ", mode " << to_string(r.mode) << ", converged " << (r.converged ? "true" : "false")
     << ", iterations " << r.iterations << ", residual " << format_general(r.residual, 10) << ", omega "
     << format_general(r.omega, 10) << "\n";
  os << "# p.u.; theta in degrees; P, Q: load positive, generation negative\n";
  os << "bus,V,theta_deg,P,Q,dg,omega_nl,V_nl,P_G,Q_G\n";
  for (int i = 0; i < c.n_buses(); ++i) {
    os << c.buses[static_cast<std::size_t>(i)].id << ',' << format_general(r.V(i), 10) << ','
       << format_general(r.theta(i) * kDeg, 10) << ',' << format_general(r.P(i), 10) << ','
       << format_general(r.Q(i), 10);
    const int k = c.dg_at_bus(i);
    if (k >= 0) {
      const DgFlow& d = r.dg[static_cast<std::size_t>(k)];
      os << ',' << d.id << ',' << format_general(d.omega_nl, 10) << ',' << format_general(d.V_nl, 10) << ','
         << format_general(d.P_G, 10) << ',' << format_general(d.Q_G, 10);
    } else {
      os << ",,,,,";
    }
    os << '\n';
  }
}

void write_steady_state_csv(std::ostream& os, const Model& model, const Eigen::VectorXd& x) {
  const Case& c = model.case_data();
  const Eigen::MatrixXd v = model.bus_voltages(x);
  const DgOutputs o = model.outputs(x);
  const int rb = c.dgs[static_cast<std::size_t>(c.reference_dg)].bus;
  const double a0 = std::atan2(v(rb, 1), v(rb, 0));
  os << "node,V_pu,theta_deg,P_G_pu,Q_G_pu,omega_nl_pu,V_nl_pu\n" << std::setprecision(10);
  for (int b = 0; b < c.n_buses(); ++b) {
    const double th = std::remainder(std::atan2(v(b, 1), v(b, 0)) - a0, 2.0 * std::numbers::pi) * 180.0 / std::numbers::pi;
    os << c.buses[static_cast<std::size_t>(b)].id << ',' << std::hypot(v(b, 0), v(b, 1)) << ',' << th;
    const int k = c.dg_at_bus(b);
    if (k >= 0) os << ',' << o.P(k) << ',' << o.Q(k) << ',' << o.omega_nl(k) << ',' << o.V_nl(k) << '\n';
    else os << ",,,,\n";
  }
}

nlohmann::json modes_report_json(const Case& c, ControlMode mode, const OperatingPoint& op, const ModalAnalysis& ma,
                                 int top) {
  nlohmann::json j;
  j["case"] = c.name;
  j["mode"] = to_string(mode);
  j["inverter"] = all_inverters(c, InverterModel::Pogaku)         ? "pogaku"
                  : all_inverters(c, InverterModel::BusRegulated) ? "bus-regulated"
                                                                  : "mixed";
  j["equilibrium"] = {{"converged", op.equilibrium.converged},
                      {"iterations", op.equilibrium.iterations},
                      {"continuation_steps", op.equilibrium.continuation_steps},
                      {"scaled_residual", op.equilibrium.residual},
                      {"scaled_residual_power_flow_state", op.equilibrium.residual_initial}};
  j["analysis"] = modes_json(ma, top);
  return j;
}

nlohmann::json modes_json(const ModalAnalysis& ma, int top) {
  nlohmann::json j;
  const Eigen::VectorXd f = ma.frequencies_hz(), z = ma.damping_ratios();
  j["n_modes"] = ma.size();
  j["max_real_part"] = ma.max_real_part();
  j["stable"] = ma.max_real_part() < 0.0;
  j["removed_states"] = ma.removed_state_names();
  nlohmann::json modes = nlohmann::json::array();
  for (int i = 0; i < ma.size(); ++i) {
    nlohmann::json states = nlohmann::json::array();
    for (const auto& [s, p] : ma.dominant_states(i, top)) states.push_back({{"state", s}, {"participation", p}});
    modes.push_back({{"mode", i + 1}, {"real", ma.eigenvalues()(i).real()}, {"imag", ma.eigenvalues()(i).imag()},
                     {"freq_hz", f(i)}, {"damping", z(i)}, {"states", states}});
  }
  j["modes"] = modes;
  return j;
}

void write_modes_text(std::ostream& os, const ModalAnalysis& ma, int rows, int top) {
  const Eigen::VectorXd f = ma.frequencies_hz(), z = ma.damping_ratios();
  os << ma.size() << " modes; largest real part " << std::setprecision(6) << ma.max_real_part() << " 1/s ("
     << (ma.max_real_part() < 0.0 ? "stable" : "UNSTABLE") << ")\n";
  os << " mode        real[1/s]        imag[1/s]   freq[Hz]  damping  most participating states\n";
  const int n = rows > 0 ? std::min(rows, ma.size()) : ma.size();
  for (int i = 0; i < n; ++i) {
    char line[200];
    std::snprintf(line, sizeof line, "%5d %16.6g %16.6g %10.4g %8.4f ", i + 1, ma.eigenvalues()(i).real(),
                  ma.eigenvalues()(i).imag(), f(i), z(i));
    os << line;
    bool first = true;
    for (const auto& [s, p] : ma.dominant_states(i, top)) {
      os << (first ? " " : ", ") << s << " " << std::fixed << std::setprecision(2) << p << std::defaultfloat;
      first = false;
    }
    os << '\n';
  }
  if (n < ma.size()) os << "(" << ma.size() - n << " faster modes not shown; --json or --csv lists all)\n";
}

void write_modes_csv(std::ostream& os, const ModalAnalysis& ma, int top) {
  const Eigen::VectorXd f = ma.frequencies_hz(), z = ma.damping_ratios();
  os << "mode,real,imag,freq_hz,damping";
  for (int t = 1; t <= top; ++t) os << ",state" << t << ",participation" << t;
  os << '\n';
  for (int i = 0; i < ma.size(); ++i) {
    os << i + 1 << ',' << format_general(ma.eigenvalues()(i).real(), 10) << ','
       << format_general(ma.eigenvalues()(i).imag(), 10) << ',' << format_general(f(i), 10) << ','
       << format_general(z(i), 10);
    for (const auto& [s, p] : ma.dominant_states(i, top)) os << ',' << s << ',' << format_general(p, 10);
    os << '\n';
  }
}

nlohmann::json sweep_json(const SweepOptions& opt, const std::vector<SweepPoint>& pts) {
  nlohmann::json j;
  j["parameter"] = to_string(opt.parameter);
  j["from"] = opt.from;
  j["to"] = opt.to;
  j["steps"] = opt.steps;
  j["mode"] = to_string(opt.mode);
  nlohmann::json arr = nlohmann::json::array();
  for (const SweepPoint& p : pts) {
    nlohmann::json ev = nlohmann::json::array();
    for (int i = 0; i < p.eigenvalues.size(); ++i) ev.push_back({p.eigenvalues(i).real(), p.eigenvalues(i).imag()});
    arr.push_back({{"factor", p.factor}, {"ok", p.ok}, {"message", p.message}, {"max_real_part", p.max_real},
                   {"eigenvalues", ev}});
  }
  j["points"] = arr;
  return j;
}

void write_sweep_csv(std::ostream& os, const std::vector<SweepPoint>& pts) {
  os << "factor,mode,real,imag\n";
  for (const SweepPoint& p : pts) {
    if (!p.ok) {
      os << "# factor " << format_general(p.factor, 10) << ": " << p.message << '\n';
      continue;
    }
    for (int i = 0; i < p.eigenvalues.size(); ++i)
      os << format_general(p.factor, 10) << ',' << i + 1 << ',' << format_general(p.eigenvalues(i).real(), 10) << ','
         << format_general(p.eigenvalues(i).imag(), 10) << '\n';
  }
}

void plot_modes(const std::filesystem::path& png, const ModalAnalysis& ma, const std::vector<SweepPoint>& sweep,
                const std::string& title, int window) {
  (void)find_gnuplot();  // says how to install gnuplot before any work when it is missing
  const std::filesystem::path dat = std::filesystem::path(png).replace_extension(".dat");
  const std::filesystem::path gp = std::filesystem::path(png).replace_extension(".gp");
  // Axis window: the `window` modes nearest the imaginary axis (the fast network modes reach -1e9 1/s).
  const int w = std::min(window, ma.size());
  double xmin = w > 0 ? ma.eigenvalues()(w - 1).real() : -1.0, xmax = ma.max_real_part(), ymax = 1.0;
  for (int i = 0; i < w; ++i) ymax = std::max(ymax, std::abs(ma.eigenvalues()(i).imag()));
  for (const SweepPoint& p : sweep)
    if (p.ok) xmax = std::max(xmax, p.max_real);
  const double span = std::max(1.0, xmax - xmin);
  xmin -= 0.05 * span;
  xmax = std::max(xmax + 0.05 * span, 0.05 * span);
  ymax *= 1.1;
  {
    std::ofstream d(dat);
    if (!d) throw std::runtime_error("plot: cannot write " + dat.string());
    d << "# index 0: eigenvalues at the operating point (real, imag) [1/s]\n";
    for (int i = 0; i < ma.size(); ++i)
      d << format_general(ma.eigenvalues()(i).real(), 10) << ' ' << format_general(ma.eigenvalues()(i).imag(), 10)
        << '\n';
    d << "\n\n# index 1: root locus (real, imag, factor)\n";
    bool any = false;
    for (const SweepPoint& p : sweep) {
      if (!p.ok) continue;
      for (int i = 0; i < p.eigenvalues.size(); ++i) {
        d << format_general(p.eigenvalues(i).real(), 10) << ' ' << format_general(p.eigenvalues(i).imag(), 10) << ' '
          << format_general(p.factor, 10) << '\n';
        any = true;
      }
    }
    if (!any) d << "nan nan nan\n";
  }
  {
    std::ofstream g(gp);
    if (!g) throw std::runtime_error("plot: cannot write " + gp.string());
    g << "set terminal pngcairo size 1400,640 enhanced font 'Sans,11'\n";
    g << "set output " << gnuplot_quoted(png) << "\n";
    g << "set multiplot layout 1," << (sweep.empty() ? 1 : 2) << " title '" << title << "'\n";
    g << "set grid\nset xlabel 'Re {/Symbol l} [1/s]'\nset ylabel 'Im {/Symbol l} [1/s]'\n";
    g << "set xrange [" << xmin << ":" << xmax << "]\nset yrange [" << -ymax << ":" << ymax << "]\n";
    g << "set arrow from 0,graph 0 to 0,graph 1 nohead dt 2 lc rgb 'red'\n";
    g << "set title 'eigenvalues nearest the imaginary axis (" << w << " of " << ma.size() << ")'\n";
    g << "plot " << gnuplot_quoted(dat) << " index 0 using 1:2 with points pt 2 ps 1.3 lc rgb 'blue' notitle\n";
    if (!sweep.empty()) {
      g << "set title 'root locus (colour: scale factor)'\nset cblabel 'factor'\nset palette rgb 33,13,10\n";
      g << "plot " << gnuplot_quoted(dat) << " index 1 using 1:2:3 with points pt 7 ps 0.6 palette notitle\n";
    }
    g << "unset multiplot\n";
  }
  run_gnuplot(gp);
}

}  // namespace pdma::microgrid
