// Scenario files (JSON, documented in docs/scenarios.md): what happens during a time-domain run — duration, output
// step, solver tolerances, the pinning policy and its decision delay, and time-ordered events (load changes,
// communication link failures and restorations, DG disconnection). Ids in files are 1-based (nodes as in the case,
// DG1..DGm); in memory DG ids and links are 0-based, node ids stay as in the case.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::simulation {

/// How the pinning set is decided at every communication change.
/// exact_stable: the exact solver's order screened by the closed loop's small-signal stability (stable_pinning.hpp).
enum class PolicyKind { fixed, exact, ga, dnn, exact_stable };
/// "fixed", "exact", "ga", "dnn", "exact-stable"; parse throws pdma::InputError on anything else.
std::string_view to_string(PolicyKind kind) noexcept;
PolicyKind parse_policy_kind(std::string_view name);

/// The "policy" object of a scenario.
struct PolicySpec {
  PolicyKind kind = PolicyKind::exact;
  pinning::PinSet set;           ///< fixed: the pinned DGs (0-based, sorted)
  pinning::GaSettings ga;        ///< ga: GA settings (seed included)
  std::string model;             ///< dnn: model file path as written in the scenario (see resolve_model_path)
  double rho_star = 10.0;        ///< required convergence rate rho* (1/s) of (33)
  /// exact-stable, and dnn with stability_screen: required margin sigma (1/s), slowest real part <= -sigma.
  double min_damping = 0.0;
  /// dnn: check the certified set on the linearised closed loop; when it misses the margin, the exact-stable
  /// search decides instead.
  bool stability_screen = false;
  friend bool operator==(const PolicySpec&, const PolicySpec&);
};

enum class EventKind { load_change, link_failure, link_restoration, dg_disconnection };
/// "load", "link_failure", "link_restoration", "dg_disconnection".
std::string_view to_string(EventKind kind) noexcept;

/// One scenario event. Which fields are meaningful depends on `kind`.
struct Event {
  double time = 0.0;                ///< s, in [0, duration]
  EventKind kind = EventKind::load_change;
  std::string note;                 ///< free text (optional)
  // load_change: every listed node's load becomes `multiplier` x its value in the case file (not cumulative), or
  // takes the given P and/or Q (p.u. on the case's S_base, at the load's reference voltage). Unset Q keeps Q.
  std::vector<int> nodes;           ///< case node ids (as in the case file)
  std::optional<double> multiplier;
  std::vector<double> p;            ///< one per node, or empty
  std::vector<double> q;            ///< one per node, or empty
  // link_failure / link_restoration: communication links between DGs (0-based, u < v, sorted).
  std::vector<pinning::Edge> links;
  // dg_disconnection: the DG (0-based).
  int dg = -1;
  friend bool operator==(const Event&, const Event&);
};

/// CVODE tolerances of a run.
struct SolverSpec {
  double rtol = 1e-6;
  double atol = 1e-8;
  double max_step = 0.0;  ///< s; 0 = no limit
  friend bool operator==(const SolverSpec&, const SolverSpec&) = default;
};

/// A whole scenario.
struct Scenario {
  std::string name;
  std::string description;
  std::string case_name;            ///< the case this scenario is written for ("" = any)
  double duration = 1.0;            ///< s
  double output_step = 1e-3;        ///< s, the recording interval
  std::uint64_t seed = 1;           ///< recorded in the run file; seeds stochastic policies through the GA seed
  SolverSpec solver;
  double decision_delay = 0.0;      ///< s between a communication change and the new pinning set taking effect
  PolicySpec policy;
  std::vector<Event> events;        ///< non-decreasing in time
  friend bool operator==(const Scenario&, const Scenario&);
};

/// Parses and validates a scenario; errors are pdma::InputError "<source>: field '<path>': <expected>".
Scenario parse_scenario_json(const nlohmann::json& j, std::string_view source);
Scenario parse_scenario_text(std::string_view text, std::string_view source);
Scenario read_scenario_file(const std::filesystem::path& path);
/// The canonical JSON of a scenario (1-based ids); parse_scenario_json(to_json(s)) == s.
nlohmann::json to_json(const Scenario& s);
/// A scenario without events: the given duration, defaults elsewhere, policy `exact`.
Scenario default_scenario(double duration);

/// What validate_against_case needs to know about a case, as plain data.
struct CaseInfo {
  std::string name;                       ///< the case's name
  std::vector<int> node_ids;              ///< every node id of the case
  std::vector<int> load_node_ids;         ///< nodes that carry a load (empty: not checked)
  int n_dg = 0;                           ///< DG1..DGm
  std::vector<pinning::Edge> comm_links;  ///< the case's communication graph (0-based)
};

/// Checks a scenario against a case: case name, node ids, load nodes, DG ids, and that every link failure names a
/// link present at that time and every restoration one failed before. Throws pdma::InputError naming `source`
/// and the field (e.g. "events[2].links[1]").
void validate_against_case(const Scenario& s, const CaseInfo& c, std::string_view source);

/// The communication graph of `c` as a pinning::Graph (throws pdma::InputError on bad links).
pinning::Graph case_graph(const CaseInfo& c);

/// Where a dnn model named in a scenario lives: `model` itself if absolute or existing relative to the working
/// directory, else relative to the scenario file's folder or one of its parents (so "models/x.json" in
/// cases/scenarios/ finds <repo>/models/x.json). Returns `model` unchanged when nothing exists.
std::filesystem::path resolve_model_path(const std::string& model, const std::filesystem::path& scenario_file);

}  // namespace pdma::simulation
