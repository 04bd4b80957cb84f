// `pdma decide`: the optimal pinning set of a communication graph (problems (33)-(34)), or the rate of a given set.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/format.hpp"
#include "pdma/infer/decide.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/pinning/result_json.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/simulation/stable_pinning.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::decide_cmd {

using namespace pdma::pinning;

struct DecideOptions {
  std::string graph;
  std::string solver = "exact";
  double control_gain = 30.0;
  double pinning_gain = 1.0;
  double rho_star = 10.0;
  std::uint64_t seed = 1;
  std::string set;
  bool json = false;
  std::string model;         ///< --model: the certified DNN decision of this model file
  bool compare = false;      ///< --compare: the exact solver's answer beside it
  bool gains_given = false;
  std::string case_file;     ///< --stable: the microgrid whose closed loop must stay stable
  bool stable = false;
  double min_damping = 0.0;  ///< --stable: required margin sigma (1/s)
  double time_limit = 0.0;   ///< seconds of the exact solver (0 = run to proof)
  std::int64_t node_limit = 0;  ///< search nodes of the exact solver (0 = run to proof)
  pdma::cli::DecoderArgs decoder;  ///< --model: the certified decoder's searches
};

double checked_gain(double v, const char* option) {
  if (!std::isfinite(v) || v <= 0.0)
    throw pdma::InputError(std::string(option) + " = " + std::to_string(v) + ": expected a finite value > 0");
  return v;
}

// "1,2,6,9" -> sorted 0-based ids; every id an integer in 1..N, none twice.
PinSet parse_set(const std::string& text, int n) {
  PinSet s;
  std::stringstream ss(text);
  std::string item;
  std::vector<std::uint8_t> seen(n, 0);
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    long id = 0;
    try {
      id = std::stol(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < item.size() && item[used] == ' ') ++used;
    if (item.empty() || used != item.size())
      throw pdma::InputError("--set '" + text + "': '" + item + "' is not an agent id (expected e.g. --set 1,2,6,9)");
    if (id < 1 || id > n)
      throw pdma::InputError("--set: agent " + std::to_string(id) + " out of range 1.." + std::to_string(n));
    if (seen[id - 1]) throw pdma::InputError("--set: agent " + std::to_string(id) + " listed twice");
    seen[id - 1] = 1;
  }
  if (text.empty()) throw pdma::InputError("--set: expected a comma-separated list of agent ids, e.g. 1,2,6,9");
  for (int i = 0; i < n; ++i)
    if (seen[i]) s.push_back(i);
  return s;
}

std::string dg_list(const PinSet& s) {
  if (s.empty()) return "(none)";
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", DG" : "DG") + std::to_string(s[i] + 1);
  return out;
}

// The lines every text answer starts with: graph, solver, set, cardinality, lambda_min, rate, feasibility.
void write_answer(std::ostream& out, const std::string& graph_path, const Graph& g, const std::string& solver,
                  const PinningResult& r, const RateParams& params) {
  out << "graph:        " << graph_path << " (" << g.n_agents() << " agents, " << g.n_edges() << " links)\n"
      << "solver:       " << solver << "\n"
      << "pinning set:  {" << dg_list(r.pinning) << "}\n"
      << "cardinality:  " << r.cardinality << "\n"
      << "lambda_min:   " << pdma::format_general(r.lambda_min, 6)
      << "   (of L + C*Psi, C = " << pdma::format_general(params.pinning_gain, 6) << ")\n"
      << "rate:         " << pdma::format_general(r.rate, 6)
      << " 1/s   (Gc * lambda_min, Gc = " << pdma::format_general(params.control_gain, 6)
      << "; required rho* = " << pdma::format_general(params.rho_star, 6) << ")\n"
      << "feasible:     " << (r.feasible ? "yes" : "no") << "\n";
}

// `--model M.json`: the certified DNN decision (infer::Decider, its defaults unless the decoder options are given)
// with the decoder's figures; the gains are the model's (the ones its decisions are certified against). `--compare`:
// the exact optimum beside it.
void run_model(const DecideOptions& o) {
  const pdma::infer::Model model = pdma::infer::load_model(o.model);
  const RateParams& params = model.decision();
  if (o.gains_given) {
    const RateParams asked(checked_gain(o.control_gain, "--control-gain"), checked_gain(o.pinning_gain, "--pinning-gain"),
                           checked_gain(o.rho_star, "--rho-star"));
    if (asked.control_gain != params.control_gain || asked.pinning_gain != params.pinning_gain ||
        asked.rho_star != params.rho_star)
      throw pdma::InputError(
          o.model + ": field 'decision': the model decides for Gc = " + pdma::format_general(params.control_gain, 6) +
          ", C = " + pdma::format_general(params.pinning_gain, 6) +
          ", rho* = " + pdma::format_general(params.rho_star, 6) +
          "; the gains given on the command line differ (omit them with --model)");
  }
  const Graph g = read_graph_file(o.graph);
  if (g.n_agents() != model.n_agents())
    throw pdma::InputError(o.graph + ": " + std::to_string(g.n_agents()) + " agents; the model " + o.model + " is for " +
                           std::to_string(model.n_agents()));
  pdma::infer::DecideOptions decode;
  o.decoder.apply(decode);
  pdma::infer::Decider decider(model, decode);
  const pdma::infer::Decision& d = decider.decide(g);
  const PinningResult r = pdma::infer::as_pinning_result(d, params);
  PinningResult ex;
  if (o.compare) ex = ExactSolver(params).solve(g);
  const float threshold = model.threshold();
  if (o.json) {
    nlohmann::json j = result_json(r, "dnn");
    j["certified"] = d.certified;
    j["repaired"] = d.repaired;
    std::vector<double> scores(d.scores.begin(), d.scores.end());
    j["scores"] = scores;
    j["decoding"] = "certified";
    j["threshold"] = static_cast<double>(threshold);
    j["model"] = o.model;
    if (o.compare) j["exact"] = result_json(ex, "exact");
    std::cout << j.dump() << "\n";
    return;
  }
  std::string scores;
  for (std::size_t i = 0; i < d.scores.size(); ++i) scores += (i ? " " : "") + pdma::format_general(d.scores[i], 3);
  write_answer(std::cout, o.graph, g,
               "dnn (" + o.model + ", certified decoding, threshold " + pdma::format_general(threshold, 6) + ")", r,
               params);
  std::cout << "certified:    " << (d.certified ? "yes" : "no")
            << (d.repaired ? " (the thresholded set was repaired)" : "") << "\n"
            << "scores:       " << scores << "   (DG1..DG" << g.n_agents() << ")\n"
            << "time:         " << pdma::format_general(r.elapsed_s * 1e6, 4) << " us\n";
  if (o.compare)
    std::cout << "exact:        {" << dg_list(ex.pinning) << "}, cardinality " << ex.cardinality << ", rate "
              << pdma::format_general(ex.rate, 6) << " 1/s, " << pdma::format_general(ex.elapsed_s * 1e6, 4) << " us\n"
              << "dnn / exact:  cardinality " << r.cardinality << " / " << ex.cardinality << ", rate ratio "
              << pdma::format_general(r.rate / ex.rate, 6) << "\n";
}

void run(const DecideOptions& o) {
  if (!o.model.empty()) return run_model(o);
  if (o.compare) throw pdma::InputError("--compare needs --model (the DNN decision to compare with the exact solver)");
  if (o.decoder.given())
    throw pdma::InputError("--search-budget, --rate-candidates, --exchange-pairs, --rate-swaps and "
                           "--swap-min-gain need --model (they set the certified decoder of its DNN decision)");
  const RateParams params(checked_gain(o.control_gain, "--control-gain"), checked_gain(o.pinning_gain, "--pinning-gain"),
                          checked_gain(o.rho_star, "--rho-star"));
  const Graph g = read_graph_file(o.graph);
  if (o.stable) {  // rho* and small-signal stability of the case's closed loop (simulation/stable_pinning.hpp)
    if (o.case_file.empty()) throw pdma::InputError("--stable: expected --case (the microgrid case to keep stable)");
    pdma::simulation::StableOptions so;
    so.min_damping = o.min_damping;
    const auto d = pdma::simulation::decide_stable(pdma::microgrid::load_case(o.case_file), g, params, so);
    if (o.json) std::cout << pdma::simulation::to_json(d, so).dump() << "\n";
    else pdma::simulation::write_stable_decision(std::cout, d, so, params);
    if (!d.found) pdma::cli::set_exit_code(1);
    return;
  }
  PinningResult r;
  std::string solver_name;
  if (!o.set.empty()) {
    r = evaluate_set(g, parse_set(o.set, g.n_agents()), params);
    solver_name = "given";
  } else {
    const SolverKind kind = parse_solver_kind(o.solver);
    if (!std::isfinite(o.time_limit) || o.time_limit < 0.0)
      throw pdma::InputError("--time-limit = " + std::to_string(o.time_limit) +
                             ": expected seconds >= 0 (0 = run to proof)");
    if (o.node_limit < 0)
      throw pdma::InputError("--node-limit = " + std::to_string(o.node_limit) +
                             ": expected search nodes >= 0 (0 = run to proof)");
    if (kind != SolverKind::exact && (o.time_limit > 0.0 || o.node_limit > 0))
      throw pdma::InputError(std::string(o.time_limit > 0.0 ? "--time-limit" : "--node-limit") +
                             " budgets the exact solver; --solver is " + std::string(to_string(kind)));
    GaSettings ga;
    ga.seed = o.seed;
    ExactBudget budget;
    budget.time_limit_s = o.time_limit;
    budget.node_limit = o.node_limit;
    r = kind == SolverKind::exact ? ExactSolver(params, ExactSolver::kMaxAgents, budget).solve(g)
                                  : make_solver(kind, params, ga)->solve(g);
    solver_name = std::string(to_string(kind));
  }
  const double elapsed_us = r.elapsed_s * 1e6;
  if (o.json) {
    const nlohmann::json j = result_json(r, solver_name);
    std::cout << j.dump() << "\n";
    return;
  }
  write_answer(std::cout, o.graph, g, solver_name, r, params);
  std::cout << "optimal:      "
            << (!o.set.empty() ? "n/a (a given set)"
                : r.optimal    ? "yes (proven)"
                               : "not proven")
            << (r.stopped
                    ? std::string("   (") +
                          (o.node_limit > 0 ? (o.time_limit > 0.0 ? "budget" : "node limit") : "time limit") +
                          " reached: k* >= " + std::to_string(r.cardinality_lower_bound) +
                          ", lambda_min at this cardinality <= " + pdma::format_general(r.lambda_upper_bound, 6) + ")"
                    : std::string())
            << "\n"
            << "time:         " << pdma::format_general(elapsed_us, 4) << " us\n";
}

const pdma::cli::Registration reg{"decide", [](CLI::App& app) {
  auto opts = std::make_shared<DecideOptions>();
  auto* sub = app.add_subcommand("decide", "Optimal pinning set of a communication graph (eqs. 33-34), or the rate of a given set");
  sub->add_option("--graph", opts->graph, "Graph file (JSON: {\"n_agents\": N, \"edges\": [[1,3],...]})")->required();
  sub->add_option("--solver", opts->solver, "exact | ga | greedy | degree")->capture_default_str();
  sub->add_option("--control-gain", opts->control_gain, "Gc (1/s)")->capture_default_str();
  sub->add_option("--pinning-gain", opts->pinning_gain, "C")->capture_default_str();
  sub->add_option("--rho-star", opts->rho_star, "required convergence rate rho* (1/s)")->capture_default_str();
  sub->add_option("--seed", opts->seed, "seed of the GA")->capture_default_str();
  sub->add_option("--set", opts->set, "evaluate this set instead of solving, e.g. 1,2,6,9 (1-based agent ids)");
  sub->add_flag("--json", opts->json, "print one JSON object");
  auto* model = sub->add_option("--model", opts->model, "certified DNN decision of this model file (gains: the model's)");
  sub->add_flag("--compare", opts->compare, "with --model: the exact solver's answer beside it");
  opts->decoder.add_to(sub);
  model->excludes(sub->get_option("--set"))->excludes(sub->get_option("--solver"))->excludes(sub->get_option("--seed"));
  sub->add_option("--case", opts->case_file, "--stable: microgrid case (cases/*.json) checked by its linearisation");
  auto* stable =
      sub->add_flag("--stable", opts->stable, "best set meeting rho* whose closed loop is small-signal stable (needs --case)");
  sub->add_option("--min-damping", opts->min_damping, "--stable: require slowest real part <= -SIGMA (1/s)")
      ->check(CLI::NonNegativeNumber);
  stable->excludes(model);
  sub->add_option("--time-limit", opts->time_limit,
                  "exact solver: stop after SECONDS with the best set found and proven bounds (0 = run to proof)")
      ->capture_default_str();
  sub->add_option("--node-limit", opts->node_limit,
                  "exact solver: the same after this many search nodes (deterministic; 0 = run to proof)")
      ->capture_default_str();
  sub->callback([opts, sub] {
    opts->gains_given = sub->count("--control-gain") + sub->count("--pinning-gain") + sub->count("--rho-star") > 0;
    run(*opts);
  });
}};

}  // namespace pdma::cli::decide_cmd
