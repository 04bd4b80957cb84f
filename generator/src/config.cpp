// Generator config: JSON parsing (strict), validation, canonical form and dataset attributes.
#include "pdma/generator/config.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/core/version.hpp"

namespace pdma::generator {
namespace {

constexpr int kMaxAgents = 255;                         // cardinality and pinning columns are uint8
constexpr int kMaxExactAgents = 20;                     // "auto" switches to the GA above this
constexpr std::int64_t kMaxTopologies = 4294967295LL;   // topology_id is uint32

std::string num(double v) {
  nlohmann::json j = v;
  return j.dump();
}

}  // namespace

std::string_view to_string(TopologyModel m) noexcept {
  switch (m) {
    case TopologyModel::watts_strogatz: return "watts_strogatz";
    case TopologyModel::erdos_renyi: return "erdos_renyi";
    case TopologyModel::barabasi_albert: return "barabasi_albert";
  }
  return "?";
}

std::string_view to_string(Labeler l) noexcept {
  switch (l) {
    case Labeler::exact: return "exact";
    case Labeler::ga: return "ga";
    case Labeler::automatic: return "auto";
  }
  return "?";
}

void GeneratorConfig::validate() const {
  auto bad = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("field '" + field + "': " + what);
  };
  if (n_agents < 2 || n_agents > kMaxAgents)
    bad("n_agents", "expected an integer 2.." + std::to_string(kMaxAgents) + ", got " + std::to_string(n_agents));
  switch (topology.model) {
    case TopologyModel::watts_strogatz:
      if (topology.k % 2 != 0 || topology.k < 2 || topology.k >= n_agents)
        bad("topology.k", "expected an even integer with 2 <= k < n_agents (" + std::to_string(n_agents) +
                              "), got " + std::to_string(topology.k));
      if (!(topology.p >= 0.0 && topology.p <= 1.0))
        bad("topology.p", "expected a probability in [0, 1], got " + num(topology.p));
      break;
    case TopologyModel::erdos_renyi:
      if (!(topology.p > 0.0 && topology.p <= 1.0))
        bad("topology.p", "expected a probability in (0, 1], got " + num(topology.p));
      break;
    case TopologyModel::barabasi_albert:
      if (topology.m < 1 || topology.m >= n_agents)
        bad("topology.m", "expected an integer with 1 <= m < n_agents (" + std::to_string(n_agents) + "), got " +
                              std::to_string(topology.m));
      break;
  }
  if (n_topologies < 1 || n_topologies > kMaxTopologies)
    bad("n_topologies", "expected an integer 1..4294967295, got " + std::to_string(n_topologies));
  auto gain = [&](const char* field, double v) {
    if (!(std::isfinite(v) && v > 0.0)) bad(field, "expected a finite number > 0, got " + num(v));
  };
  gain("control_gain", rate.control_gain);
  gain("pinning_gain", rate.pinning_gain);
  gain("rho_star", rate.rho_star);
  if (chunk_size < 1) bad("chunk_size", "expected an integer >= 1 (base topologies per chunk), got " +
                              std::to_string(chunk_size));
  if (labeler == Labeler::exact && n_agents > pinning::ExactSolver::kMaxAgents)
    bad("labeler", "the exact solver handles N <= " + std::to_string(pinning::ExactSolver::kMaxAgents) +
                       "; use \"ga\" or \"auto\" for N = " + std::to_string(n_agents));
  if (exact_node_limit < 0)
    bad("exact_node_limit", "expected an integer >= 0 (search nodes per sample, 0 = run to proof), got " +
                                std::to_string(exact_node_limit));
  try {
    ga_settings().validate();
  } catch (const std::invalid_argument& e) {
    bad("ga", e.what());
  }
}

pinning::SolverKind GeneratorConfig::label_solver() const noexcept {
  if (labeler == Labeler::exact) return pinning::SolverKind::exact;
  if (labeler == Labeler::ga) return pinning::SolverKind::ga;
  return n_agents <= kMaxExactAgents ? pinning::SolverKind::exact : pinning::SolverKind::ga;
}

pinning::GaSettings GeneratorConfig::ga_settings() const {
  pinning::GaSettings g = ga;
  g.seed = seed;
  return g;
}

nlohmann::json GeneratorConfig::to_json() const {
  nlohmann::json topo;
  topo["model"] = std::string(to_string(topology.model));
  switch (topology.model) {
    case TopologyModel::watts_strogatz:
      topo["k"] = topology.k;
      topo["p"] = topology.p;
      break;
    case TopologyModel::erdos_renyi: topo["p"] = topology.p; break;
    case TopologyModel::barabasi_albert: topo["m"] = topology.m; break;
  }
  nlohmann::json gaj = {{"population", ga.population},       {"generations", ga.generations},
                        {"tournament", ga.tournament},       {"crossover_rate", ga.crossover_rate},
                        {"mutation_rate", ga.mutation_rate}, {"elites", ga.elites},
                        {"stall_generations", ga.stall_generations}};
  nlohmann::json j = {{"description", description},
          {"n_agents", n_agents},
          {"topology", topo},
          {"n_topologies", n_topologies},
          {"disruption", {{"include_disconnected", include_disconnected}}},
          {"labeler", std::string(to_string(labeler))},
          {"ga", gaj},
          {"control_gain", rate.control_gain},
          {"pinning_gain", rate.pinning_gain},
          {"rho_star", rate.rho_star},
          {"seed", seed},
          {"chunk_size", chunk_size},
          {"dedupe", dedupe}};
  if (exact_node_limit > 0) j["exact_node_limit"] = exact_node_limit;  // absent = 0: older configs keep their bytes
  return j;
}

std::string GeneratorConfig::canonical_json() const { return to_json().dump(); }

dataset::Attributes GeneratorConfig::attributes() const {
  dataset::Attributes a;
  a.n_agents = n_agents;
  a.topology_model = std::string(to_string(topology.model));
  switch (topology.model) {
    case TopologyModel::watts_strogatz:
      a.ws_k = topology.k;
      a.ws_p = topology.p;
      break;
    case TopologyModel::erdos_renyi: a.er_p = topology.p; break;
    case TopologyModel::barabasi_albert: a.ba_m = topology.m; break;
  }
  a.n_topologies = n_topologies;
  a.include_disconnected = include_disconnected;
  a.dedupe = dedupe;
  a.control_gain = rate.control_gain;
  a.pinning_gain = rate.pinning_gain;
  a.rho_star = rate.rho_star;
  a.seed = seed;
  a.labeler = std::string(pinning::to_string(label_solver()));
  a.created_utc = dataset::utc_now_iso8601();
  a.pdma_version = kVersion;
  a.complete = false;
  a.config = canonical_json();
  return a;
}

GeneratorConfig parse_config(const nlohmann::json& j, std::string_view source) {
  const std::string src(source);
  io::ObjectReader r(j, src);
  GeneratorConfig c;
  c.description = r.get_or<std::string>("description", "");
  c.n_agents = r.get<int>("n_agents");
  if (c.n_agents < 2 || c.n_agents > kMaxAgents)
    r.fail("n_agents", "expected an integer 2.." + std::to_string(kMaxAgents) + ", got " + std::to_string(c.n_agents));
  {
    io::ObjectReader t = r.object("topology");
    const std::string model = t.get<std::string>("model");
    if (model == "watts_strogatz") {
      c.topology.model = TopologyModel::watts_strogatz;
      c.topology.k = t.get<int>("k");
      c.topology.p = t.get<double>("p");
    } else if (model == "erdos_renyi") {
      c.topology.model = TopologyModel::erdos_renyi;
      c.topology.p = t.get<double>("p");
    } else if (model == "barabasi_albert") {
      c.topology.model = TopologyModel::barabasi_albert;
      c.topology.m = t.get<int>("m");
    } else {
      t.fail("model", "expected \"watts_strogatz\", \"erdos_renyi\" or \"barabasi_albert\", got \"" + model + "\"");
    }
    t.finish();
  }
  c.n_topologies = r.get<std::int64_t>("n_topologies");
  if (r.has("disruption")) {
    io::ObjectReader d = r.object("disruption");
    c.include_disconnected = d.get_or<bool>("include_disconnected", false);
    d.finish();
  }
  const std::string lab = r.get_or<std::string>("labeler", "auto");
  if (lab == "exact") c.labeler = Labeler::exact;
  else if (lab == "ga") c.labeler = Labeler::ga;
  else if (lab == "auto") c.labeler = Labeler::automatic;
  else r.fail("labeler", "expected \"exact\", \"ga\" or \"auto\", got \"" + lab + "\"");
  if (r.has("ga")) {
    io::ObjectReader g = r.object("ga");
    c.ga.population = g.get_or<int>("population", c.ga.population);
    c.ga.generations = g.get_or<int>("generations", c.ga.generations);
    c.ga.tournament = g.get_or<int>("tournament", c.ga.tournament);
    c.ga.crossover_rate = g.get_or<double>("crossover_rate", c.ga.crossover_rate);
    c.ga.mutation_rate = g.get_or<double>("mutation_rate", c.ga.mutation_rate);
    c.ga.elites = g.get_or<int>("elites", c.ga.elites);
    c.ga.stall_generations = g.get_or<int>("stall_generations", c.ga.stall_generations);
    g.finish();
  }
  c.rate.control_gain = r.get_or<double>("control_gain", c.rate.control_gain);
  c.rate.pinning_gain = r.get_or<double>("pinning_gain", c.rate.pinning_gain);
  c.rate.rho_star = r.get_or<double>("rho_star", c.rate.rho_star);
  c.seed = r.get<std::uint64_t>("seed");
  c.chunk_size = r.get_or<int>("chunk_size", c.chunk_size);
  c.dedupe = r.get_or<bool>("dedupe", false);
  c.exact_node_limit = r.get_or<std::int64_t>("exact_node_limit", 0);
  r.finish();
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(src + ": " + e.what());
  }
  return c;
}

GeneratorConfig read_config_file(const std::filesystem::path& path) {
  return parse_config(io::read_json_file(path), path.string());
}

std::string first_difference(const std::string& a, const std::string& b) {
  if (a == b) return "";
  nlohmann::json ja, jb;
  try {
    ja = nlohmann::json::parse(a);
    jb = nlohmann::json::parse(b);
  } catch (const nlohmann::json::exception&) {
    return "(config)";
  }
  const nlohmann::json patch = nlohmann::json::diff(ja, jb);
  if (patch.empty()) return "";
  std::string p = patch[0].value("path", std::string("/"));
  if (!p.empty() && p[0] == '/') p.erase(0, 1);
  for (char& ch : p)
    if (ch == '/') ch = '.';
  return p.empty() ? "(config)" : p;
}

}  // namespace pdma::generator
