// Microgrid case description (the in-memory form of a cases/*.json file; format in docs/cases.md).
//
// Conventions of the in-memory case, whatever units the file used:
// - everything is per unit on the case's system base (S_base, V_base, f_base); Z_base = V_base^2 / S_base;
// - reactances and susceptances are given at f_base (x = omega_b L / Z_base, b = omega_b C Z_base), so that at a
//   per-unit frequency omega the reactance is omega * x;
// - frequencies (omega_nl, omega_ref) in p.u. of omega_b = 2 pi f_base; time in seconds;
// - droop mp in p.u. frequency per p.u. power, nq in p.u. voltage per p.u. reactive power (eq. 3);
// - DG and communication ids are the file's 1-based ids; internal indices are 0-based positions in the vectors.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace pdma::microgrid {

/// Which control layer drives the DGs' no-load set points: primary droop only, or PDMA secondary control.
enum class ControlMode { Primary, Secondary };

/// System base values (SI).
struct Base {
  double S_VA = 1.0e6;   ///< apparent power base [VA]
  double V_V = 1.0;      ///< voltage base [V]
  double f_Hz = 50.0;    ///< frequency base [Hz]
  /// omega_b = 2 pi f_base [rad/s].
  double omega() const;
  /// Z_base = V_base^2 / S_base [ohm].
  double Z() const;
};

/// A network node.
struct Bus {
  int id = 0;            ///< the file's id
  std::string name;      ///< optional label
};

/// A series RL line between two buses (p.u., x at f_base), eq. (6).
struct Line {
  int from = 0;          ///< bus index (0-based)
  int to = 0;            ///< bus index (0-based)
  double r = 0.0;
  double x = 0.0;
};

/// Load model: a series RL impedance (eq. 7) or an exponential (voltage-dependent) power load.
enum class LoadModel { Impedance, Exponential };

/// A load at one bus. Exponential: P = P0 (V/V0)^alpha, Q = Q0 (V/V0)^beta (p.u.).
struct Load {
  int bus = 0;           ///< bus index (0-based)
  LoadModel model = LoadModel::Impedance;
  double r = 0.0, x = 0.0;                                   ///< Impedance: series R and X at f_base
  double P0 = 0.0, Q0 = 0.0, V0 = 1.0, alpha = 0.0, beta = 0.0;  ///< Exponential
};

/// Which inverter equations a DG runs (docs/microgrid.md, "Inverter models"):
/// - Pogaku: the published model (Pogaku, Prodanovic & Green 2007): p~, q~ from the capacitor voltage vo and the
///   output current io (eq. 1), voltage reference vo_d* = V_nl - nq Q, vo_q* = 0 (eq. 3);
/// - BusRegulated: p~, q~ from the bus voltage vb, vo_d* = V* + |vb + (rc + j omega xc) io| - |vb| (the coupling drop
///   compensated so that |vb| follows the droop exactly; its steady state is the power flow (12)).
enum class InverterModel { Pogaku, BusRegulated };

/// "pogaku" / "bus-regulated".
std::string to_string(InverterModel m);
/// Parses "pogaku" / "bus-regulated"; throws std::invalid_argument otherwise.
InverterModel parse_inverter_model(const std::string& s);

/// Inverter, LCL filter and inner-controller parameters of one DG, in p.u. of the SYSTEM base (Pogaku 2007).
struct InverterParams {
  InverterModel model = InverterModel::Pogaku;  ///< the equations this DG runs
  double omega_c = 0.0;  ///< power-measurement low-pass cut-off [rad/s], eq. (2)
  double rf = 0.0;       ///< filter-inductor resistance
  double xf = 0.0;       ///< filter inductor Lf as reactance at f_base
  double bf = 0.0;       ///< filter capacitor Cf as susceptance at f_base
  double rc = 0.0;       ///< coupling-inductor resistance
  double xc = 0.0;       ///< coupling inductor Lc as reactance at f_base
  double Kpv = 0.0;      ///< voltage PI proportional gain [p.u. admittance]
  double Kiv = 0.0;      ///< voltage PI integral gain [p.u. admittance / s]
  double Kpc = 0.0;      ///< current PI proportional gain [p.u. impedance]
  double Kic = 0.0;      ///< current PI integral gain [p.u. impedance / s]
  double F = 0.0;        ///< output-current feed-forward gain [-]
};

/// One droop-controlled inverter DG.
struct Dg {
  int id = 0;            ///< the file's 1-based DG id (used by the communication graph and pinning set)
  int bus = 0;           ///< bus index (0-based)
  double mp = 0.0;       ///< omega-P droop (eq. 3)
  double nq = 0.0;       ///< V-Q droop (eq. 3)
  double rating = 1.0;   ///< rating [p.u. of S_base]
  double omega_nl = 1.0; ///< primary-control no-load frequency set point (eq. 12), p.u.
  double V_nl = 1.0;     ///< primary-control no-load voltage set point (eq. 12), p.u.
  InverterParams inverter;
};

/// Secondary (PDMA) control, eqs. (22) and (24): references, gains, communication graph and pinning set.
struct Secondary {
  double omega_ref = 1.0;    ///< p.u.
  double V_ref = 1.0;        ///< p.u.
  double Cv = 30.0;          ///< voltage consensus gain [1/s]
  double C_omega = 30.0;     ///< frequency consensus gain [1/s]
  double CP = 30.0;          ///< power-sharing gain [1/s]
  double Cgv = 1.0;          ///< voltage pinning gain [-]
  double Cg_omega = 1.0;     ///< frequency pinning gain [-]
  std::vector<std::pair<int, int>> links;  ///< undirected communication links, DG indices (0-based), u < v
  std::vector<int> pinned;                 ///< pinned DG indices (0-based), ascending
};

/// A whole microgrid case (system per unit).
struct Case {
  std::string name;
  std::string description;
  std::string source;           ///< the file it was read from (for messages)
  Base base;
  double rN = 1000.0;           ///< virtual resistance at every node (eq. 8), p.u.
  int reference_dg = 0;         ///< DG index whose d-q frame is the common D-Q frame (angle reference)
  ControlMode control = ControlMode::Secondary;  ///< the case's default control mode (CLI default)
  InverterModel inverter = InverterModel::Pogaku; ///< the case-wide inverter model (a DG's own entry overrides it)
  std::vector<Bus> buses;
  std::vector<Line> lines;
  std::vector<Load> loads;
  std::vector<Dg> dgs;
  Secondary secondary;

  int n_buses() const { return static_cast<int>(buses.size()); }
  int n_dgs() const { return static_cast<int>(dgs.size()); }
  /// Index of the bus with file id `id`, or -1.
  int bus_index(int id) const;
  /// Index of the DG at bus index `bus`, or -1.
  int dg_at_bus(int bus) const;
};

/// Reads and validates a case file; throws pdma::InputError naming the file and field on any problem.
Case load_case(const std::filesystem::path& path);

/// Parses and validates a case from JSON; `source` names it in messages.
Case parse_case(const nlohmann::json& j, const std::string& source);

/// Checks the structural rules of a case (connected, every island has a DG, indices in range, positive
/// impedances and parameters); throws pdma::InputError with `source` and the field named.
void validate_case(const Case& c);

/// The case with every DG's inverter model set to `m` (and the case-wide default too).
Case with_inverter_model(Case c, InverterModel m);

/// True when every DG runs `m`.
bool all_inverters(const Case& c, InverterModel m);

/// Pogaku et al. (2007) inverter parameters in p.u. of the inverter's own rating (10 kVA, 381 V, 50 Hz base).
InverterParams pogaku_per_unit();

/// Converts inverter parameters in p.u. of a DG's own rating to p.u. of the system base (rating in p.u. of S_base):
/// impedances scale by 1/rating, admittances (bf, Kpv, Kiv) by rating.
InverterParams inverter_to_system_base(const InverterParams& own, double rating);

}  // namespace pdma::microgrid
