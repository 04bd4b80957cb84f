// Reports of power flows and modal analyses as text tables, JSON and CSV (what `pdma powerflow` and
// `pdma modes` print), and the eigenvalue / root-locus figure (gnuplot, run as an external program).
// All quantities in the case's system p.u.; angles in degrees; eigenvalues in 1/s; frequencies in Hz.
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/microgrid/modal.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/microgrid/power_flow.hpp"

namespace pdma::microgrid {

/// The power-flow result as JSON: status, per bus V/theta/P/Q, per DG omega_nl/V_nl/P_G/Q_G, totals and losses.
nlohmann::json power_flow_json(const Case& c, const PowerFlowResult& r);
/// A human-readable table.
void write_power_flow_text(std::ostream& os, const Case& c, const PowerFlowResult& r);
/// CSV: one row per bus (bus, V, theta_deg, P, Q, dg, omega_nl, V_nl, P_G, Q_G), preceded by '#' status lines.
void write_power_flow_csv(std::ostream& os, const Case& c, const PowerFlowResult& r);

/// Modes as JSON: every eigenvalue with frequency, damping and its `top` most participating states.
nlohmann::json modes_json(const ModalAnalysis& ma, int top = 3);
/// What `pdma modes --json` prints (and pdma.modes returns): case, control mode, inverter model ("pogaku",
/// "bus-regulated" or "mixed"), the equilibrium's convergence and residuals, and modes_json(ma, top).
nlohmann::json modes_report_json(const Case& c, ControlMode mode, const OperatingPoint& op, const ModalAnalysis& ma,
                                 int top = 3);
/// The steady state x of `model` as CSV, one row per bus: node id, |v| (p.u.), angle (deg, relative to the
/// reference DG's bus, as Table II), and for a DG bus its P, Q (measured by its inverter model), omega_nl, V_nl.
void write_steady_state_csv(std::ostream& os, const Model& model, const Eigen::VectorXd& x);
/// Modes as a text table (`rows` slowest modes; all when rows <= 0).
void write_modes_text(std::ostream& os, const ModalAnalysis& ma, int rows = 40, int top = 3);
/// CSV: mode, real, imag, freq_hz, damping, then the top states and their participation.
void write_modes_csv(std::ostream& os, const ModalAnalysis& ma, int top = 3);

/// Sweep as JSON (per factor: ok, message, max real part, eigenvalues as [re, im] pairs).
nlohmann::json sweep_json(const SweepOptions& opt, const std::vector<SweepPoint>& pts);
/// Sweep as CSV: factor, mode, real, imag (one row per eigenvalue), failed points as '#' lines.
void write_sweep_csv(std::ostream& os, const std::vector<SweepPoint>& pts);

/// Renders eigenvalues (and the root locus, when `sweep` is non-empty) to a PNG with gnuplot. Writes the data next
/// to the figure (FILE.dat, FILE.gp). `window` modes nearest the imaginary axis set the axis limits. Throws
/// std::runtime_error with a clear message when gnuplot is missing or fails.
void plot_modes(const std::filesystem::path& png, const ModalAnalysis& ma, const std::vector<SweepPoint>& sweep,
                const std::string& title, int window = 40);

}  // namespace pdma::microgrid
