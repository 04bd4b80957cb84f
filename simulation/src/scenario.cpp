// Scenario files: strict parsing (pdma/core/json_reader.hpp), validation, canonical JSON, case cross-checks.
#include "pdma/simulation/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "pdma/core/error.hpp"
#include "pdma/core/format.hpp"
#include "pdma/core/json_reader.hpp"

namespace pdma::simulation {

using io::ObjectReader;
using io::field_error;

std::string_view to_string(PolicyKind kind) noexcept {
  switch (kind) {
    case PolicyKind::fixed: return "fixed";
    case PolicyKind::exact: return "exact";
    case PolicyKind::ga: return "ga";
    case PolicyKind::dnn: return "dnn";
    case PolicyKind::exact_stable: return "exact-stable";
  }
  return "?";
}

PolicyKind parse_policy_kind(std::string_view name) {
  if (name == "fixed") return PolicyKind::fixed;
  if (name == "exact") return PolicyKind::exact;
  if (name == "ga") return PolicyKind::ga;
  if (name == "dnn") return PolicyKind::dnn;
  if (name == "exact-stable") return PolicyKind::exact_stable;
  throw InputError("unknown pinning policy '" + std::string(name) + "': expected fixed, exact, ga, dnn or exact-stable");
}

std::string_view to_string(EventKind kind) noexcept {
  switch (kind) {
    case EventKind::load_change: return "load";
    case EventKind::link_failure: return "link_failure";
    case EventKind::link_restoration: return "link_restoration";
    case EventKind::dg_disconnection: return "dg_disconnection";
  }
  return "?";
}

bool operator==(const PolicySpec& a, const PolicySpec& b) {
  const auto& x = a.ga;
  const auto& y = b.ga;
  return a.kind == b.kind && a.set == b.set && a.model == b.model && a.rho_star == b.rho_star &&
         a.min_damping == b.min_damping && a.stability_screen == b.stability_screen &&
         x.population == y.population && x.generations == y.generations && x.tournament == y.tournament &&
         x.crossover_rate == y.crossover_rate && x.mutation_rate == y.mutation_rate && x.elites == y.elites &&
         x.stall_generations == y.stall_generations && x.seed == y.seed;
}
bool operator==(const Event& a, const Event& b) {
  return a.time == b.time && a.kind == b.kind && a.note == b.note && a.nodes == b.nodes &&
         a.multiplier == b.multiplier && a.p == b.p && a.q == b.q && a.links == b.links && a.dg == b.dg;
}
bool operator==(const Scenario& a, const Scenario& b) {
  return a.name == b.name && a.description == b.description && a.case_name == b.case_name &&
         a.duration == b.duration && a.output_step == b.output_step && a.seed == b.seed && a.solver == b.solver &&
         a.decision_delay == b.decision_delay && a.policy == b.policy && a.events == b.events;
}

namespace {

double positive(ObjectReader& r, std::string_view key, double value) {
  if (!(value > 0.0)) r.fail(key, "expected a number > 0, got " + format_general(value, 12));
  return value;
}

// A list of 1-based links [[a, b], ...] -> sorted 0-based edges; refuses self-loops, bad shapes and duplicates.
std::vector<pinning::Edge> read_links(ObjectReader& r, std::string_view key) {
  const nlohmann::json& v = r.at(key);
  const std::string fld = r.field(key);
  if (!v.is_array() || v.empty())
    throw InputError(field_error(r.source(), fld, "expected a non-empty array of links [a, b] (1-based DG ids)"));
  std::vector<pinning::Edge> out;
  std::set<pinning::Edge> seen;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string f = fld + "[" + std::to_string(i) + "]";
    if (!v[i].is_array() || v[i].size() != 2)
      throw InputError(field_error(r.source(), f, "expected a link [a, b] of two DG ids, got " +
                                                       (v[i].is_array() ? "an array of " + std::to_string(v[i].size())
                                                                        : io::json_type_name(v[i]))));
    const int a = r.convert<int>(v[i][0], f + "[0]");
    const int b = r.convert<int>(v[i][1], f + "[1]");
    if (a < 1 || b < 1)
      throw InputError(field_error(r.source(), f, "DG ids are 1-based: expected ids >= 1, got [" +
                                                       std::to_string(a) + ", " + std::to_string(b) + "]"));
    if (a == b)
      throw InputError(field_error(r.source(), f, "a link joins two different DGs, got [" + std::to_string(a) +
                                                       ", " + std::to_string(b) + "]"));
    const pinning::Edge e{std::min(a, b) - 1, std::max(a, b) - 1};
    if (!seen.insert(e).second)
      throw InputError(field_error(r.source(), f, "link [" + std::to_string(e.u + 1) + ", " +
                                                       std::to_string(e.v + 1) + "] is listed twice"));
    out.push_back(e);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// A number applying to every node, or an array with one value per node.
std::vector<double> per_node(ObjectReader& r, std::string_view key, std::size_t n_nodes) {
  const nlohmann::json* v = r.find(key);
  if (!v) return {};
  if (v->is_number()) return std::vector<double>(n_nodes, r.convert<double>(*v, r.field(key)));
  auto out = r.convert<std::vector<double>>(*v, r.field(key));
  if (out.size() != n_nodes)
    r.fail(key, "expected a number or an array of " + std::to_string(n_nodes) + " values (one per node), got " +
                    std::to_string(out.size()));
  return out;
}

Event read_event(const nlohmann::json& j, const std::string& source, const std::string& path, double duration) {
  ObjectReader r(j, source, path);
  Event e;
  e.time = r.get<double>("time");
  if (e.time < 0.0 || e.time > duration)
    r.fail("time", "expected a time in [0, duration] = [0, " + format_general(duration, 12) + "] s, got " +
                       format_general(e.time, 12));
  const std::string kind = r.get<std::string>("kind");
  e.note = r.get_or<std::string>("note", "");
  if (kind == "load") {
    e.kind = EventKind::load_change;
    e.nodes = r.get<std::vector<int>>("nodes");
    if (e.nodes.empty()) r.fail("nodes", "expected a non-empty array of node ids");
    std::set<int> seen;
    for (std::size_t i = 0; i < e.nodes.size(); ++i) {
      const std::string f = r.field("nodes") + "[" + std::to_string(i) + "]";
      if (e.nodes[i] < 1) throw InputError(field_error(source, f, "expected a node id >= 1, got " + std::to_string(e.nodes[i])));
      if (!seen.insert(e.nodes[i]).second)
        throw InputError(field_error(source, f, "node " + std::to_string(e.nodes[i]) + " is listed twice"));
    }
    if (r.has("multiplier")) {
      if (r.has("P") || r.has("Q")) r.fail("multiplier", "give either 'multiplier' or 'P'/'Q', not both");
      e.multiplier = r.get<double>("multiplier");
      if (*e.multiplier < 0.0) r.fail("multiplier", "expected a number >= 0, got " + format_general(*e.multiplier, 12));
    } else {
      e.p = per_node(r, "P", e.nodes.size());
      e.q = per_node(r, "Q", e.nodes.size());
      if (e.p.empty() && e.q.empty())
        throw InputError(field_error(source, path, "a load event needs 'multiplier' or 'P' and/or 'Q'"));
    }
  } else if (kind == "link_failure" || kind == "link_restoration") {
    e.kind = kind == "link_failure" ? EventKind::link_failure : EventKind::link_restoration;
    e.links = read_links(r, "links");
  } else if (kind == "dg_disconnection") {
    e.kind = EventKind::dg_disconnection;
    const int dg = r.get<int>("dg");
    if (dg < 1) r.fail("dg", "expected a 1-based DG id >= 1, got " + std::to_string(dg));
    e.dg = dg - 1;
  } else {
    r.fail("kind", "expected 'load', 'link_failure', 'link_restoration' or 'dg_disconnection', got '" + kind + "'");
  }
  r.finish();
  return e;
}

PolicySpec read_policy(ObjectReader r) {
  PolicySpec p;
  const std::string kind = r.get<std::string>("kind");
  try {
    p.kind = parse_policy_kind(kind);
  } catch (const InputError&) {
    r.fail("kind", "expected 'fixed', 'exact', 'ga', 'dnn' or 'exact-stable', got '" + kind + "'");
  }
  p.rho_star = r.get_or<double>("rho_star", p.rho_star);
  if (!(p.rho_star > 0.0)) r.fail("rho_star", "expected a number > 0, got " + format_general(p.rho_star, 12));
  switch (p.kind) {
    case PolicyKind::fixed: {
      const auto ids = r.get<std::vector<int>>("set");
      if (ids.empty()) r.fail("set", "expected a non-empty array of 1-based DG ids");
      std::set<int> seen;
      for (std::size_t i = 0; i < ids.size(); ++i) {
        const std::string f = r.field("set") + "[" + std::to_string(i) + "]";
        if (ids[i] < 1) throw InputError(field_error(r.source(), f, "expected a DG id >= 1, got " + std::to_string(ids[i])));
        if (!seen.insert(ids[i]).second)
          throw InputError(field_error(r.source(), f, "DG " + std::to_string(ids[i]) + " is listed twice"));
        p.set.push_back(ids[i] - 1);
      }
      std::sort(p.set.begin(), p.set.end());
      break;
    }
    case PolicyKind::exact: break;
    case PolicyKind::ga: {
      if (r.has("settings")) {
        ObjectReader g = r.object("settings");
        auto& s = p.ga;
        s.population = g.get_or<int>("population", s.population);
        s.generations = g.get_or<int>("generations", s.generations);
        s.tournament = g.get_or<int>("tournament", s.tournament);
        s.crossover_rate = g.get_or<double>("crossover_rate", s.crossover_rate);
        s.mutation_rate = g.get_or<double>("mutation_rate", s.mutation_rate);
        s.elites = g.get_or<int>("elites", s.elites);
        s.stall_generations = g.get_or<int>("stall_generations", s.stall_generations);
        s.seed = g.get_or<std::uint64_t>("seed", s.seed);
        g.finish();
        try {
          s.validate();
        } catch (const std::invalid_argument& ex) {
          throw InputError(field_error(r.source(), r.field("settings"), ex.what()));
        }
      }
      break;
    }
    case PolicyKind::dnn: {
      p.model = r.get<std::string>("model");
      if (p.model.empty()) r.fail("model", "expected the path of a model file");
      p.stability_screen = r.get_or<bool>("stability_screen", false);
      break;
    }
    case PolicyKind::exact_stable: break;
  }
  if (p.kind == PolicyKind::exact_stable || p.kind == PolicyKind::dnn) {
    p.min_damping = r.get_or<double>("min_damping", 0.0);
    if (!(p.min_damping >= 0.0) || !std::isfinite(p.min_damping))
      r.fail("min_damping", "expected a number >= 0 (1/s), got " + format_general(p.min_damping, 12));
  }
  r.finish();
  return p;
}

}  // namespace

Scenario parse_scenario_json(const nlohmann::json& j, std::string_view source_view) {
  const std::string source(source_view);
  ObjectReader r(j, source);
  Scenario s;
  if (r.has("format")) {
    const auto f = r.get<std::string>("format");
    if (f != "pdma-scenario") r.fail("format", "expected \"pdma-scenario\", got \"" + f + "\"");
  }
  if (r.has("version")) {
    const int v = r.get<int>("version");
    if (v != 1) r.fail("version", "expected 1 (the only scenario version), got " + std::to_string(v));
  }
  s.name = r.get_or<std::string>("name", "");
  s.description = r.get_or<std::string>("description", "");
  s.case_name = r.get_or<std::string>("case", "");
  s.duration = positive(r, "duration", r.get<double>("duration"));
  s.output_step = positive(r, "output_step", r.get_or<double>("output_step", s.output_step));
  if (s.output_step > s.duration)
    r.fail("output_step", "expected at most the duration (" + format_general(s.duration, 12) + " s), got " +
                              format_general(s.output_step, 12));
  if (s.duration / s.output_step > 1e8)
    r.fail("output_step", "more than 1e8 output points: expected a larger output step");
  s.seed = r.get_or<std::uint64_t>("seed", s.seed);
  if (r.has("solver")) {
    ObjectReader sr = r.object("solver");
    s.solver.rtol = sr.get_or<double>("rtol", s.solver.rtol);
    if (!(s.solver.rtol > 0.0 && s.solver.rtol < 1.0))
      sr.fail("rtol", "expected a number in (0, 1), got " + format_general(s.solver.rtol, 12));
    s.solver.atol = sr.get_or<double>("atol", s.solver.atol);
    if (!(s.solver.atol > 0.0)) sr.fail("atol", "expected a number > 0, got " + format_general(s.solver.atol, 12));
    s.solver.max_step = sr.get_or<double>("max_step", s.solver.max_step);
    if (s.solver.max_step < 0.0)
      sr.fail("max_step", "expected a number >= 0 (0: no limit), got " + format_general(s.solver.max_step, 12));
    sr.finish();
  }
  s.decision_delay = r.get_or<double>("decision_delay", 0.0);
  if (s.decision_delay < 0.0)
    r.fail("decision_delay", "expected a delay >= 0 s, got " + format_general(s.decision_delay, 12));
  if (r.has("policy")) s.policy = read_policy(r.object("policy"));
  if (const nlohmann::json* ev = r.find("events")) {
    if (!ev->is_array()) r.fail("events", "expected an array of events, got " + io::json_type_name(*ev));
    for (std::size_t i = 0; i < ev->size(); ++i) {
      const std::string path = "events[" + std::to_string(i) + "]";
      Event e = read_event((*ev)[i], source, path, s.duration);
      if (!s.events.empty() && e.time < s.events.back().time)
        throw InputError(field_error(source, path + ".time",
                                     "events must be in time order: " + format_general(e.time, 12) + " s comes after " +
                                         format_general(s.events.back().time, 12) + " s"));
      s.events.push_back(std::move(e));
    }
  }
  r.finish();
  return s;
}

Scenario parse_scenario_text(std::string_view text, std::string_view source) {
  return parse_scenario_json(io::parse_json_text(text, source), source);
}

Scenario read_scenario_file(const std::filesystem::path& path) {
  return parse_scenario_json(io::read_json_file(path), path.string());
}

Scenario default_scenario(double duration) {
  if (!(std::isfinite(duration) && duration > 0.0))
    throw std::invalid_argument("default scenario: duration must be > 0 s, got " + format_general(duration, 12));
  Scenario s;
  s.name = "no-events";
  s.duration = duration;
  s.output_step = std::min(s.output_step, duration);
  return s;
}

nlohmann::json to_json(const Scenario& s) {
  nlohmann::json j;
  j["format"] = "pdma-scenario";
  j["version"] = 1;
  if (!s.name.empty()) j["name"] = s.name;
  if (!s.description.empty()) j["description"] = s.description;
  if (!s.case_name.empty()) j["case"] = s.case_name;
  j["duration"] = s.duration;
  j["output_step"] = s.output_step;
  j["seed"] = s.seed;
  j["solver"] = {{"rtol", s.solver.rtol}, {"atol", s.solver.atol}, {"max_step", s.solver.max_step}};
  j["decision_delay"] = s.decision_delay;
  nlohmann::json p;
  p["kind"] = std::string(to_string(s.policy.kind));
  p["rho_star"] = s.policy.rho_star;
  if (s.policy.kind == PolicyKind::fixed) {
    nlohmann::json set = nlohmann::json::array();
    for (int i : s.policy.set) set.push_back(i + 1);
    p["set"] = set;
  } else if (s.policy.kind == PolicyKind::ga) {
    const auto& g = s.policy.ga;
    p["settings"] = {{"population", g.population},   {"generations", g.generations},
                     {"tournament", g.tournament},   {"crossover_rate", g.crossover_rate},
                     {"mutation_rate", g.mutation_rate}, {"elites", g.elites},
                     {"stall_generations", g.stall_generations}, {"seed", g.seed}};
  } else if (s.policy.kind == PolicyKind::dnn) {
    p["model"] = s.policy.model;
    p["stability_screen"] = s.policy.stability_screen;
  }
  if (s.policy.kind == PolicyKind::dnn || s.policy.kind == PolicyKind::exact_stable) p["min_damping"] = s.policy.min_damping;
  j["policy"] = p;
  nlohmann::json ev = nlohmann::json::array();
  for (const Event& e : s.events) {
    nlohmann::json o;
    o["time"] = e.time;
    o["kind"] = std::string(to_string(e.kind));
    if (!e.note.empty()) o["note"] = e.note;
    switch (e.kind) {
      case EventKind::load_change:
        o["nodes"] = e.nodes;
        if (e.multiplier) o["multiplier"] = *e.multiplier;
        if (!e.p.empty()) o["P"] = e.p;
        if (!e.q.empty()) o["Q"] = e.q;
        break;
      case EventKind::link_failure:
      case EventKind::link_restoration: {
        nlohmann::json links = nlohmann::json::array();
        for (const auto& l : e.links) links.push_back({l.u + 1, l.v + 1});
        o["links"] = links;
        break;
      }
      case EventKind::dg_disconnection: o["dg"] = e.dg + 1; break;
    }
    ev.push_back(o);
  }
  j["events"] = ev;
  return j;
}

pinning::Graph case_graph(const CaseInfo& c) {
  if (c.n_dg < 1) throw InputError("case '" + c.name + "': expected at least one DG");
  try {
    return pinning::Graph::from_edges(c.n_dg, c.comm_links);
  } catch (const std::invalid_argument& e) {
    throw InputError("case '" + c.name + "': communication graph: " + e.what());
  }
}

void validate_against_case(const Scenario& s, const CaseInfo& c, std::string_view source_view) {
  const std::string source(source_view);
  auto fail = [&](const std::string& field, const std::string& msg) { throw InputError(field_error(source, field, msg)); };
  const std::string cname = "case '" + c.name + "'";
  if (!s.case_name.empty() && !c.name.empty() && s.case_name != c.name)
    fail("case", "the scenario is written for case '" + s.case_name + "', but the case given is '" + c.name + "'");
  const std::set<int> nodes(c.node_ids.begin(), c.node_ids.end());
  const std::set<int> loads(c.load_node_ids.begin(), c.load_node_ids.end());
  const pinning::Graph base = case_graph(c);
  std::set<pinning::Edge> present;
  for (const auto& e : base.edges()) present.insert(e);
  const std::set<pinning::Edge> original = present;
  std::vector<bool> connected(static_cast<std::size_t>(c.n_dg), true);
  auto link_text = [](const pinning::Edge& e) {
    std::string t(1, '[');
    t += std::to_string(e.u + 1);
    t += ", ";
    t += std::to_string(e.v + 1);
    t += ']';
    return t;
  };
  if (s.policy.kind == PolicyKind::fixed)
    for (std::size_t i = 0; i < s.policy.set.size(); ++i)
      if (s.policy.set[i] >= c.n_dg)
        fail("policy.set", "DG " + std::to_string(s.policy.set[i] + 1) + " does not exist: " + cname + " has DG1..DG" +
                               std::to_string(c.n_dg));
  for (std::size_t k = 0; k < s.events.size(); ++k) {
    const Event& e = s.events[k];
    const std::string path = "events[" + std::to_string(k) + "]";
    switch (e.kind) {
      case EventKind::load_change:
        for (std::size_t i = 0; i < e.nodes.size(); ++i) {
          const std::string f = path + ".nodes[" + std::to_string(i) + "]";
          if (!nodes.count(e.nodes[i])) fail(f, "node " + std::to_string(e.nodes[i]) + " is not a node of " + cname);
          if (!loads.empty() && !loads.count(e.nodes[i]))
            fail(f, "node " + std::to_string(e.nodes[i]) + " carries no load in " + cname);
        }
        break;
      case EventKind::link_failure:
      case EventKind::link_restoration:
        for (std::size_t i = 0; i < e.links.size(); ++i) {
          const auto& l = e.links[i];
          const std::string f = path + ".links";
          if (l.v >= c.n_dg)
            fail(f, "link " + link_text(l) + " names DG" + std::to_string(l.v + 1) + ", but " + cname + " has DG1..DG" +
                        std::to_string(c.n_dg));
          if (e.kind == EventKind::link_failure) {
            if (!present.count(l))
              fail(f, "link " + link_text(l) + " cannot fail at t = " + format_general(e.time, 12) + " s: " +
                          (original.count(l) ? "it has already failed"
                                             : "it is not a link of the communication graph of " + cname));
            present.erase(l);
          } else {
            if (!original.count(l))
              fail(f, "link " + link_text(l) + " cannot be restored: it is not a link of the communication graph of " + cname);
            if (present.count(l))
              fail(f, "link " + link_text(l) + " cannot be restored at t = " + format_general(e.time, 12) +
                          " s: it has not failed");
            present.insert(l);
          }
        }
        break;
      case EventKind::dg_disconnection:
        if (e.dg >= c.n_dg)
          fail(path + ".dg", "DG " + std::to_string(e.dg + 1) + " does not exist: " + cname + " has DG1..DG" + std::to_string(c.n_dg));
        if (!connected[e.dg]) fail(path + ".dg", "DG " + std::to_string(e.dg + 1) + " is already disconnected");
        connected[e.dg] = false;
        if (std::none_of(connected.begin(), connected.end(), [](bool b) { return b; }))
          fail(path + ".dg", "disconnecting DG " + std::to_string(e.dg + 1) + " leaves no DG in the microgrid");
        break;
    }
  }
}

std::filesystem::path resolve_model_path(const std::string& model, const std::filesystem::path& scenario_file) {
  namespace fs = std::filesystem;
  const fs::path m(model);
  std::error_code ec;
  if (m.is_absolute() || fs::exists(m, ec)) return m;
  fs::path dir = scenario_file.has_parent_path() ? fs::absolute(scenario_file, ec).parent_path() : fs::current_path(ec);
  while (!dir.empty()) {
    if (fs::exists(dir / m, ec)) return dir / m;
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return m;
}

}  // namespace pdma::simulation
