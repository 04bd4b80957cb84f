// Parsing and validation of the pipeline config (docs/pipeline.md, "Configuration").
#include "pdma/pipeline/config.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"

namespace pdma::pipeline {

namespace fs = std::filesystem;

std::optional<fs::path> find_upwards(const fs::path& name, const fs::path& base_dir) {
  std::error_code ec;
  if (name.is_absolute()) {
    if (fs::exists(name, ec)) return name;
    return std::nullopt;
  }
  fs::path dir = base_dir.empty() ? fs::path(".") : base_dir;
  // Walk up lexically first (keeps "cases/../datasets/x.json" readable), then through the absolute parents.
  fs::path abs = fs::absolute(dir, ec).lexically_normal();
  for (int depth = 0; depth < 64; ++depth) {
    const fs::path candidate = (abs / name).lexically_normal();
    if (fs::exists(candidate, ec)) {
      // Report it relative to the working directory when it lies below it (shorter messages and report lines).
      const fs::path rel = candidate.lexically_relative(fs::current_path(ec));
      if (!rel.empty() && *rel.begin() != "..") return rel;
      return candidate;
    }
    if (!abs.has_relative_path()) break;
    abs = abs.parent_path();
  }
  return std::nullopt;
}

namespace {

fs::path resolve_file(io::ObjectReader& r, std::string_view key, const fs::path& base_dir) {
  const std::string name = r.get<std::string>(key);
  if (name.empty()) r.fail(key, "expected a file name, got an empty string");
  const auto found = find_upwards(name, base_dir);
  if (!found)
    r.fail(key, "file '" + name + "' not found (relative paths are looked up from the config's folder " +
                    base_dir.string() + " and its parents)");
  return *found;
}

/// A config given as a file name (string) or inline (object): returns the JSON and says where it came from.
template <class Parse>
auto sub_config(io::ObjectReader& parent, std::string_view key, const fs::path& base_dir, std::string& source_out,
                Parse parse) {
  io::ObjectReader r = parent.object(key);
  const nlohmann::json* c = r.find("config");
  if (c == nullptr) r.fail("config", "missing key (a file name or an inline object)");
  if (c->is_string()) {
    const fs::path file = resolve_file(r, "config", base_dir);
    source_out = file.string();
    r.finish();
    return parse(io::read_json_file(file), file.string());
  }
  if (!c->is_object())
    r.fail("config", "expected a file name (string) or an inline config (object), got " + io::json_type_name(*c));
  source_out = "inline";
  r.finish();
  return parse(*c, r.source() + " (" + r.field("config") + ")");
}

}  // namespace

PipelineConfig parse_pipeline_config(const nlohmann::json& j, const std::string& source, const fs::path& base_dir) {
  io::ObjectReader r(j, source);
  PipelineConfig c;
  c.source = source;
  const std::string format = r.get<std::string>("format");
  if (format != "pdma-pipeline") r.fail("format", "expected \"pdma-pipeline\", got \"" + format + "\"");
  const int version = r.get<int>("version");
  if (version != 1) r.fail("version", "expected 1, got " + std::to_string(version));
  c.description = r.get_or<std::string>("description", "");
  c.threads = r.get_or<int>("threads", 0);
  if (c.threads < 0 || c.threads > 1024) r.fail("threads", "expected 0..1024 (0 = all cores)");

  auto parse_gen = [](const nlohmann::json& g, const std::string& src) { return generator::parse_config(g, src); };
  c.dataset = sub_config(r, "dataset", base_dir, c.dataset_source, parse_gen);
  c.test_set = sub_config(r, "test_set", base_dir, c.test_set_source, parse_gen);
  if (r.has("proven_test_set"))
    c.proven_test_set = sub_config(r, "proven_test_set", base_dir, c.proven_test_set_source, parse_gen);
  auto parse_trainer = [](const nlohmann::json& t, const std::string& src) {
    trainer::TrainerConfig tc = trainer::TrainerConfig::from_json(t, src);
    try {
      tc.validate();
    } catch (const std::invalid_argument& e) {
      throw InputError(src + ": " + e.what());
    }
    return tc;
  };
  c.trainer = sub_config(r, "train", base_dir, c.trainer_source, parse_trainer);

  if (r.has("evaluate")) {
    io::ObjectReader e = r.object("evaluate");
    c.evaluate.max_samples = e.get_or<std::size_t>("max_samples", c.evaluate.max_samples);
    c.evaluate.latency_samples = e.get_or<std::size_t>("latency_samples", c.evaluate.latency_samples);
    c.evaluate.solver_samples = e.get_or<std::size_t>("solver_samples", c.evaluate.solver_samples);
    c.evaluate.ga_samples = e.get_or<std::size_t>("ga_samples", c.evaluate.ga_samples);
    c.evaluate.solver_time_limit = e.get_or<double>("solver_time_limit", c.evaluate.solver_time_limit);
    if (!std::isfinite(c.evaluate.solver_time_limit) || c.evaluate.solver_time_limit < 0.0)
      e.fail("solver_time_limit", "expected seconds >= 0 (0 = no limit)");
    if (e.has("search_budget")) {
      c.evaluate.search_budget = e.get<int>("search_budget");
      if (*c.evaluate.search_budget < 0 || *c.evaluate.search_budget > 1000000)
        e.fail("search_budget", "expected 0..1000000");
    }
    if (e.has("rate_candidates")) {
      c.evaluate.rate_candidates = e.get<int>("rate_candidates");
      if (*c.evaluate.rate_candidates < 0 || *c.evaluate.rate_candidates > 1000000)
        e.fail("rate_candidates", "expected 0..1000000");
    }
    c.evaluate.exchange_pairs = e.get_or<int>("exchange_pairs", c.evaluate.exchange_pairs);
    if (c.evaluate.exchange_pairs < 0 || c.evaluate.exchange_pairs > 1000000)
      e.fail("exchange_pairs", "expected 0..1000000");
    c.evaluate.rate_swaps = e.get_or<int>("rate_swaps", c.evaluate.rate_swaps);
    if (c.evaluate.rate_swaps < 0 || c.evaluate.rate_swaps > 1000000) e.fail("rate_swaps", "expected 0..1000000");
    c.evaluate.swap_min_gain = e.get_or<double>("swap_min_gain", c.evaluate.swap_min_gain);
    if (!(c.evaluate.swap_min_gain >= 0.0 && c.evaluate.swap_min_gain < 1.0))
      e.fail("swap_min_gain", "expected a value in [0, 1)");
    e.finish();
  }

  if (r.has("simulation")) {
    io::ObjectReader s = r.object("simulation");
    c.until = s.get_or<double>("until", 0.0);
    if (c.until < 0) s.fail("until", "expected a time >= 0 s (0 = each scenario's duration)");
    c.figures = s.get_or<bool>("figures", true);
    const nlohmann::json& runs = s.at("runs");
    if (!runs.is_array()) s.fail("runs", "expected an array of runs, got " + io::json_type_name(runs));
    std::set<std::string> names;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      io::ObjectReader run(runs[i], source, s.field("runs") + "[" + std::to_string(i) + "]");
      RunSpec spec;
      spec.name = run.get<std::string>("name");
      const bool name_ok = !spec.name.empty() && spec.name.size() <= 64 &&
                           std::all_of(spec.name.begin(), spec.name.end(), [](char ch) {
                             return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '-' || ch == '_';
                           });
      if (!name_ok) run.fail("name", "expected 1-64 characters of a-z, 0-9, '-', '_', got \"" + spec.name + "\"");
      if (!names.insert(spec.name).second) run.fail("name", "duplicate run name \"" + spec.name + "\"");
      spec.scenario = resolve_file(run, "scenario", base_dir);
      if (const nlohmann::json* p = run.find("policy")) {
        const std::string kind = run.convert<std::string>(*p, run.field("policy"));
        try {
          spec.policy = simulation::parse_policy_kind(kind);
        } catch (const InputError&) {
          run.fail("policy", "expected \"fixed\", \"exact\", \"ga\" or \"dnn\", got \"" + kind + "\"");
        }
      }
      run.finish();
      c.runs.push_back(std::move(spec));
    }
    if (!c.runs.empty()) c.case_file = resolve_file(s, "case", base_dir);
    else if (s.has("case")) (void)s.at("case");
    s.finish();
  }
  r.finish();
  c.validate();
  return c;
}

PipelineConfig read_pipeline_config(const fs::path& path) {
  const nlohmann::json j = io::read_json_file(path);
  return parse_pipeline_config(j, path.string(), path.has_parent_path() ? path.parent_path() : fs::path("."));
}

void PipelineConfig::validate() const {
  const std::string src = source.string();
  auto fail = [&](const std::string& field, const std::string& what) {
    throw InputError(io::field_error(src, field, what));
  };
  const auto& d = dataset;
  // A test set answers the dataset's problem (33)-(34) for the same N, on graphs independent of the training data.
  auto check_test_set = [&](const std::string& key, const generator::GeneratorConfig& t) {
    if (t.n_agents != d.n_agents)
      fail(key + ".config.n_agents", "expected the dataset's N = " + std::to_string(d.n_agents) + ", got " +
                                         std::to_string(t.n_agents));
    if (t.rate.control_gain != d.rate.control_gain || t.rate.pinning_gain != d.rate.pinning_gain ||
        t.rate.rho_star != d.rate.rho_star)
      fail(key + ".config", "expected the dataset's gains (control_gain, pinning_gain, rho_star): the labels must "
                            "answer the same problem (33)-(34)");
    if (t.seed == d.seed)
      fail(key + ".config.seed", "expected a seed different from the dataset's (" + std::to_string(d.seed) +
                                     "): the test set must be independent of the training data");
  };
  check_test_set("test_set", test_set);
  if (proven_test_set) {
    const auto& p = *proven_test_set;
    if (p.label_solver() != pinning::SolverKind::exact)
      fail("proven_test_set.config.labeler",
           "expected \"exact\" (the optimum the model is compared with), got \"" +
               std::string(generator::to_string(p.labeler)) + "\" (labels by " +
               std::string(pinning::to_string(p.label_solver())) + ")");
    check_test_set("proven_test_set", p);
  }
  if (threads < 0) fail("threads", "expected >= 0");
  if (until < 0) fail("simulation.until", "expected >= 0");
  if (!runs.empty() && case_file.empty()) fail("simulation.case", "missing key");
}

namespace {

nlohmann::json optional_json(const std::optional<int>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }

}  // namespace

nlohmann::json PipelineConfig::to_json() const {
  nlohmann::json runs_json = nlohmann::json::array();
  for (const auto& r : runs)
    runs_json.push_back({{"name", r.name},
                         {"scenario", r.scenario.string()},
                         {"policy", r.policy ? nlohmann::json(std::string(simulation::to_string(*r.policy)))
                                             : nlohmann::json(nullptr)}});
  nlohmann::json j = {{"format", "pdma-pipeline"},
          {"version", 1},
          {"description", description},
          {"threads", threads},
          {"dataset", {{"source", dataset_source}, {"config", dataset.to_json()}}},
          {"test_set", {{"source", test_set_source}, {"config", test_set.to_json()}}},
          {"train", {{"source", trainer_source}, {"config", trainer.to_json()}}},
          {"evaluate",
           {{"max_samples", evaluate.max_samples},
            {"latency_samples", evaluate.latency_samples},
            {"solver_samples", evaluate.solver_samples},
            {"ga_samples", evaluate.ga_samples},
            {"solver_time_limit", evaluate.solver_time_limit},
            {"search_budget", optional_json(evaluate.search_budget)},
            {"rate_candidates", optional_json(evaluate.rate_candidates)},
            {"exchange_pairs", evaluate.exchange_pairs},
            {"rate_swaps", evaluate.rate_swaps},
            {"swap_min_gain", evaluate.swap_min_gain}}},
          {"simulation",
           {{"case", case_file.string()}, {"until", until}, {"figures", figures}, {"runs", runs_json}}}};
  if (proven_test_set)  // only when given: the canonical form of the configs without it is unchanged
    j["proven_test_set"] = {{"source", proven_test_set_source}, {"config", proven_test_set->to_json()}};
  return j;
}

}  // namespace pdma::pipeline
