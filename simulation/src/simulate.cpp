// simulate(): case + scenario -> operating point -> MicrogridPlant -> run_simulation -> run file + summary.
#include "pdma/simulation/simulate.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include "pdma/core/error.hpp"
#include "pdma/core/format.hpp"
#include "pdma/simulation/microgrid_plant.hpp"
#include "pdma/simulation/run_file.hpp"

namespace pdma::simulation {

namespace fs = std::filesystem;

std::string_view to_string(StartKind k) noexcept {
  switch (k) {
    case StartKind::power_flow: return "powerflow";
    case StartKind::zero: return "zero";
    case StartKind::state_file: return "file";
  }
  return "?";
}

namespace {

[[noreturn]] void bad_option(const std::string& field, const std::string& what) {
  throw InputError("simulate: option '" + field + "': " + what);
}

// Writes `text` to `path` through a temporary file and a rename (a reader never sees half a file).
void write_text_atomically(const fs::path& path, const std::string& text) {
  fs::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(tmp.string() + ": cannot be opened for writing");
    out << text;
    out.flush();
    if (!out) throw std::runtime_error(tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path.string() + ": cannot be written (" + ec.message() + ")");
}

CaseInfo case_info(const microgrid::Case& c) {
  CaseInfo info;
  info.name = c.name;
  for (const auto& b : c.buses) info.node_ids.push_back(b.id);
  for (const auto& l : c.loads) info.load_node_ids.push_back(c.buses[static_cast<std::size_t>(l.bus)].id);
  info.n_dg = c.n_dgs();
  for (const auto& [u, v] : c.secondary.links) info.comm_links.push_back(pinning::Edge{u, v});
  return info;
}

bool same(double a, double b) { return std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(b)); }

}  // namespace

void SimulateOptions::validate() const {
  if (case_path.empty()) bad_option("case", "a case file is required");
  if (out.empty()) bad_option("out", "an output run file is required");
  if (scenario_path && scenario_path->empty()) bad_option("scenario", "empty path");
  std::error_code ec;
  if (fs::exists(out, ec) && (fs::equivalent(out, case_path, ec) ||
                              (scenario_path && fs::exists(*scenario_path, ec) && fs::equivalent(out, *scenario_path, ec))))
    bad_option("out", "'" + out.string() + "' is an input file");
  if (!(std::isfinite(until) && until >= 0.0))
    bad_option("until", "expected a time >= 0 s, got " + format_general(until));
  if (start == StartKind::state_file && state_file.empty())
    bad_option("from", "start from a state file needs the file's path");
  if (start != StartKind::state_file && !state_file.empty())
    bad_option("from", "a state file is given but the start is '" + std::string(to_string(start)) + "'");
  if (rtol && !(std::isfinite(*rtol) && *rtol > 0.0 && *rtol < 1.0))
    bad_option("rtol", "expected 0 < rtol < 1, got " + format_general(*rtol));
  if (atol && !(std::isfinite(*atol) && *atol > 0.0))
    bad_option("atol", "expected atol > 0, got " + format_general(*atol));
  if (max_step && !(std::isfinite(*max_step) && *max_step >= 0.0))
    bad_option("max-step", "expected max_step >= 0 s (0 = no limit), got " + format_general(*max_step));
  if (max_steps && *max_steps < 1) bad_option("max-steps", "expected >= 1, got " + std::to_string(*max_steps));
  if (!(std::isfinite(flush_interval) && flush_interval > 0.0))
    bad_option("flush_interval", "expected > 0 s, got " + format_general(flush_interval));
  if (decide_options.decoding != infer::Decoding::certified)
    bad_option("decoding", "in-loop dnn decisions must use certified decoding (raw decoding may miss rho*)");
  try {
    summary.validate();
  } catch (const std::invalid_argument& e) {
    bad_option("summary", e.what());
  }
  if (policy && *policy != PolicyKind::dnn && (model || !model_path.empty()))
    bad_option("model", "a model is given but the policy is '" + std::string(to_string(*policy)) + "'");
}

fs::path sibling_path(const fs::path& run, std::string_view suffix) {
  fs::path p = run;
  p.replace_extension();
  p += std::string(suffix);
  return p;
}

DnnFunction make_dnn_function(const infer::Model& model, int n_dg, const infer::DecideOptions& options) {
  if (model.n_agents() != n_dg)
    throw InputError(model.source() + ": the model decides for N = " + std::to_string(model.n_agents()) +
                     " agents, the microgrid has " + std::to_string(n_dg) + " DGs");
  if (options.decoding != infer::Decoding::certified)
    throw InputError("dnn policy: in-loop decisions must use certified decoding");
  auto decider = std::make_shared<infer::Decider>(model, options, 1);
  auto padded = std::make_shared<pinning::Graph>(n_dg);
  return [decider, padded, n_dg](const pinning::Graph& g) -> pinning::PinSet {
    if (g.n_agents() == n_dg) return decider->decide(g).pinning;
    // Fewer agents (disconnected DGs): the network sees the active DGs as agents 0..k-1 and the missing ones as
    // isolated agents k..N-1. Certified decoding then pins every isolated agent (an unpinned isolated agent has
    // lambda_min = 0); dropping those pins leaves the active block, and its lambda_min, unchanged.
    const int k = g.n_agents();
    *padded = pinning::Graph(n_dg);
    for (const pinning::Edge& e : g.edges()) padded->add_edge(e.u, e.v);
    pinning::PinSet out;
    for (int i : decider->decide(*padded).pinning)
      if (i < k) out.push_back(i);
    return out;
  };
}

SimulateReport simulate(const SimulateOptions& opt) {
  opt.validate();
  auto log = [&](const std::string& s) {
    if (opt.log) opt.log(s);
  };

  // ---- inputs -------------------------------------------------------------------------------------------------
  const microgrid::Case c = opt.inverter ? microgrid::with_inverter_model(microgrid::load_case(opt.case_path), *opt.inverter)
                                         : microgrid::load_case(opt.case_path);
  const std::string scenario_source = opt.scenario_path ? opt.scenario_path->string() : std::string("(no scenario)");
  Scenario sc = opt.scenario_path ? read_scenario_file(*opt.scenario_path)
                                  : default_scenario(opt.until > 0.0 ? opt.until : 1.0);
  const CaseInfo info = case_info(c);
  validate_against_case(sc, info, scenario_source);
  if (opt.until > sc.duration * (1.0 + 1e-12))
    bad_option("until", format_general(opt.until) + " s is beyond the scenario's duration " +
                            format_general(sc.duration) + " s (" + scenario_source + ")");
  if (opt.policy) sc.policy.kind = *opt.policy;
  if (sc.policy.kind == PolicyKind::fixed && sc.policy.set.empty()) sc.policy.set = c.secondary.pinned;
  if (sc.policy.kind == PolicyKind::fixed && sc.policy.set.empty())
    throw InputError(scenario_source + ": field 'policy.set': the fixed policy needs a pinning set (the case " +
                     opt.case_path.string() + " has none either)");
  const microgrid::ControlMode mode = opt.mode ? *opt.mode : c.control;

  pinning::RateParams params;
  try {
    params = pinning::RateParams(c.secondary.C_omega, c.secondary.Cg_omega, sc.policy.rho_star);
  } catch (const std::invalid_argument& e) {
    throw InputError(opt.case_path.string() + ": secondary gains: " + e.what());
  }

  // ---- the dnn model -------------------------------------------------------------------------------------------
  std::shared_ptr<const infer::Model> model;
  std::string model_note;
  if (sc.policy.kind == PolicyKind::dnn) {
    if (opt.model) {
      model = opt.model;
    } else {
      fs::path path = opt.model_path;
      if (path.empty() && !sc.policy.model.empty())
        path = resolve_model_path(sc.policy.model, opt.scenario_path ? *opt.scenario_path : fs::path());
      if (path.empty())
        throw InputError("simulate: the dnn policy needs a model (option --model, or \"model\" in the scenario's "
                         "policy)");
      infer::LoadOptions lo;
      lo.expected_agents = c.n_dgs();
      model = std::make_shared<const infer::Model>(infer::load_model(path, lo));
      log("model " + path.string() + " loaded and verified");
    }
    const pinning::RateParams& md = model->decision();
    if (!same(md.control_gain, params.control_gain) || !same(md.pinning_gain, params.pinning_gain) ||
        !same(md.rho_star, params.rho_star))
      throw InputError(model->source() + ": the model certifies decisions for Gc = " + format_general(md.control_gain) +
                       ", C = " + format_general(md.pinning_gain) + ", rho* = " + format_general(md.rho_star) +
                       "; this run needs Gc = " + format_general(params.control_gain) +
                       " (case C_omega), C = " + format_general(params.pinning_gain) +
                       " (case Cg_omega), rho* = " + format_general(params.rho_star) + " (scenario policy.rho_star)");
    model_note = (model->source().empty() ? std::string("(in memory)") : model->source()) +
                 " sha256:" + model->hash();
    // The recorded scenario names the model that decides (a scenario whose own policy is not dnn has none).
    sc.policy.model = model->source().empty() ? std::string("(in memory)") : model->source();
  }

  // ---- operating point and initial state ------------------------------------------------------------------------
  microgrid::OperatingPoint op = microgrid::operating_point(c, mode);
  if (!op.power_flow.converged || !op.model)
    throw InputError(opt.case_path.string() + ": no operating point in " + microgrid::to_string(mode) +
                     " mode: " + op.equilibrium.message);
  Eigen::VectorXd x0;
  std::string start_note(to_string(opt.start));
  switch (opt.start) {
    case StartKind::power_flow:
      if (!op.equilibrium.converged)
        throw InputError(opt.case_path.string() + ": the steady state of the power flow was not found (" +
                         op.equilibrium.message + ")");
      x0 = op.equilibrium.x;
      log("steady state: scaled residual " + format_general(op.equilibrium.residual) + " (power-flow state " +
          format_general(op.equilibrium.residual_initial) + ", " + std::to_string(op.equilibrium.iterations) +
          " Newton steps" +
          (op.equilibrium.continuation_steps > 0
               ? ", " + std::to_string(op.equilibrium.continuation_steps) + " pseudo-transient steps"
               : std::string()) +
          ")");
      break;
    case StartKind::zero: x0 = op.model->zero_state(); break;
    case StartKind::state_file: {
      const StateSnapshot st = read_state(opt.state_file);
      const auto& names = op.model->state_names();
      if (st.names != names)
        throw InputError(opt.state_file.string() + ": the stored state (" + std::to_string(st.names.size()) +
                         " states) is not a state of case " + c.name + " (" + std::to_string(names.size()) +
                         " states; names must match in order)");
      x0 = st.x;
      start_note = "file:" + opt.state_file.string() + " (t = " + format_general(st.time) + " s)";
      break;
    }
  }

  std::vector<double> v0;
  for (const auto& l : c.loads) v0.push_back(l.model == microgrid::LoadModel::Exponential ? l.V0 : 1.0);
  std::vector<int> nodes;
  if (opt.record_node_voltages) nodes = info.node_ids;
  MicrogridPlant plant(std::move(*op.model), v0, nodes);
  const pinning::Graph comm0 = case_graph(info);

  DnnFunction dnn;
  if (model) dnn = make_dnn_function(*model, c.n_dgs(), opt.decide_options);
  PolicyEngine engine(make_decider(sc.policy, params, dnn, &c), params, sc.decision_delay);

  IntegratorSettings is = integrator_settings(sc.solver);
  if (opt.rtol) is.rtol = *opt.rtol;
  if (opt.atol) is.atol = *opt.atol;
  if (opt.max_step) is.max_step = *opt.max_step;
  if (opt.max_steps) is.max_steps = *opt.max_steps;
  is.linear_solver = opt.linear_solver;
  is.validate();

  RunMetadata meta;
  meta.case_name = c.name;
  meta.scenario_json = to_json(sc).dump();
  meta.seed = sc.seed;
  meta.policy = std::string(to_string(sc.policy.kind));
  meta.n_dg = c.n_dgs();
  meta.node_ids = nodes;
  meta.mp.resize(c.n_dgs());
  meta.nq.resize(c.n_dgs());
  for (int k = 0; k < c.n_dgs(); ++k) {
    meta.mp(k) = c.dgs[static_cast<std::size_t>(k)].mp;
    meta.nq(k) = c.dgs[static_cast<std::size_t>(k)].nq;
  }
  meta.omega_ref = c.secondary.omega_ref;
  meta.v_ref = c.secondary.V_ref;
  meta.control_gain = params.control_gain;
  meta.pinning_gain = params.pinning_gain;
  meta.rho_star = params.rho_star;
  meta.control_mode = microgrid::to_string(mode);
  meta.start = start_note;
  meta.model = model_note;

  // ---- the run ----------------------------------------------------------------------------------------------------
  std::error_code ec;
  if (opt.out.has_parent_path()) fs::create_directories(opt.out.parent_path(), ec);
  SimulateReport rep;
  rep.case_name = c.name;
  rep.policy = sc.policy.kind;
  rep.mode = mode;
  rep.run_path = opt.out;
  RunControl ctl;
  ctl.stop = opt.stop;
  ctl.flush_interval = opt.flush_interval;
  log("simulating " + c.name + " (" + microgrid::to_string(mode) + ", " + std::to_string(plant.size()) +
      " states) with scenario " + sc.name + ", policy " + meta.policy);

  auto write_outputs = [&]() {
    const RunData run = read_run(opt.out);
    rep.summary = summarize(run, opt.summary);
    if (opt.write_summary) {
      nlohmann::json j = to_json(rep.summary);
      j["run_file"] = opt.out.string();
      j["status"] = run.status;
      j["control_mode"] = meta.control_mode;
      j["start"] = meta.start;
      if (!meta.model.empty()) j["model"] = meta.model;
      j["simulated_s"] = run.time.size() ? run.time(run.time.size() - 1) : 0.0;
      if (!run.error.empty()) j["error"] = run.error;
      rep.summary_path = sibling_path(opt.out, ".summary.json");
      write_text_atomically(rep.summary_path, j.dump(2) + "\n");
    }
    if (opt.csv) {
      rep.csv_path = sibling_path(opt.out, ".csv");
      write_run_csv(run, rep.csv_path);
    }
    rep.simulated_s = run.time.size() ? run.time(run.time.size() - 1) : 0.0;
  };

  {
    RunWriter writer(opt.out, meta);
    try {
      rep.result = run_simulation(plant, x0, sc, comm0, engine, writer, is, opt.until, ctl);
    } catch (const SolverError&) {
      try {
        write_outputs();  // the summary of the part that ran
      } catch (...) {
      }
      throw;
    }
  }
  rep.interrupted = rep.result.interrupted;
  rep.complete = !rep.interrupted;
  write_outputs();
  return rep;
}

}  // namespace pdma::simulation
