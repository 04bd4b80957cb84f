// `pdma dataset info` statistics and `pdma dataset check` validation.
#include "pdma/generator/inspect.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "pdma/core/error.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::generator {
namespace {

constexpr std::int64_t kBlock = 1 << 15;
constexpr std::size_t kMaxProblems = 20;
constexpr int kMaxExactCheckAgents = 20;

bool close_rel(double a, double b, double rel) { return std::abs(a - b) <= rel * std::max(1.0, std::abs(b)); }

}  // namespace

DatasetStats compute_stats(const dataset::DatasetReader& reader) {
  const int n = reader.n_agents();
  const double rho = reader.attributes().rho_star;
  DatasetStats s;
  s.samples = reader.n_samples();
  s.cardinality_histogram.assign(static_cast<std::size_t>(n) + 1, 0);
  s.pin_counts.assign(static_cast<std::size_t>(n), 0);
  s.rate_min = std::numeric_limits<double>::infinity();
  s.rate_max = -std::numeric_limits<double>::infinity();
  double rate_sum = 0.0;
  std::int64_t last_topology = -1;
  std::set<std::uint32_t> out_of_order;  // topology ids are grouped; count distinct ones robustly anyway
  dataset::Rows r(n);
  for (std::int64_t b = 0; b < s.samples; b += kBlock) {
    reader.read(b, std::min(s.samples, b + kBlock), r);
    for (std::size_t i = 0; i < r.size(); ++i) {
      const std::uint8_t k = r.cardinality[i];
      if (k <= n) ++s.cardinality_histogram[k];
      for (int a = 0; a < n; ++a) s.pin_counts[static_cast<std::size_t>(a)] += r.pinning[i * n + a] ? 1 : 0;
      s.optimal += r.optimal[i] ? 1 : 0;
      s.feasible += r.rate[i] >= rho * (1.0 - 1e-12) ? 1 : 0;
      s.max_removed_links = std::max<std::int64_t>(s.max_removed_links, r.removed_links[i]);
      s.rate_min = std::min(s.rate_min, r.rate[i]);
      s.rate_max = std::max(s.rate_max, r.rate[i]);
      rate_sum += r.rate[i];
      if (static_cast<std::int64_t>(r.topology_id[i]) != last_topology) {
        if (static_cast<std::int64_t>(r.topology_id[i]) > last_topology) {
          ++s.topologies;
        } else {
          out_of_order.insert(r.topology_id[i]);
        }
        last_topology = r.topology_id[i];
      }
    }
  }
  if (s.samples == 0) s.rate_min = s.rate_max = 0.0;
  s.rate_mean = s.samples > 0 ? rate_sum / static_cast<double>(s.samples) : 0.0;
  s.content_hash = reader.content_hash();
  return s;
}

nlohmann::json stats_to_json(const dataset::DatasetReader& reader, const DatasetStats& s) {
  const dataset::Attributes& a = reader.attributes();
  nlohmann::json attrs = {{"format", std::string(dataset::kFormatName)},
                          {"format_version", a.format_version},
                          {"n_agents", a.n_agents},
                          {"topology_model", a.topology_model},
                          {"n_topologies", a.n_topologies},
                          {"include_disconnected", a.include_disconnected},
                          {"dedupe", a.dedupe},
                          {"control_gain", a.control_gain},
                          {"pinning_gain", a.pinning_gain},
                          {"rho_star", a.rho_star},
                          {"seed", a.seed},
                          {"labeler", a.labeler},
                          {"created_utc", a.created_utc},
                          {"pdma_version", a.pdma_version},
                          {"complete", a.complete}};
  if (a.ws_k) attrs["ws_k"] = *a.ws_k;
  if (a.ws_p) attrs["ws_p"] = *a.ws_p;
  if (a.er_p) attrs["er_p"] = *a.er_p;
  if (a.ba_m) attrs["ba_m"] = *a.ba_m;
  if (a.shard_first_topology) attrs["shard_first_topology"] = *a.shard_first_topology;
  if (a.shard_n_topologies) attrs["shard_n_topologies"] = *a.shard_n_topologies;
  // Provenance a file written by another tool did not carry: null ("unknown"), and listed under "unknown".
  for (const std::string& u : a.unknown) attrs[u] = nullptr;
  nlohmann::json unknown = a.unknown;
  for (const char* column : {"optimal", "topology_id", "removed_links"})
    if (!reader.has_column(column)) unknown.push_back(std::string("dataset '") + column + "'");
  nlohmann::json hist = nlohmann::json::object();
  for (std::size_t k = 0; k < s.cardinality_histogram.size(); ++k)
    if (s.cardinality_histogram[k] > 0) hist[std::to_string(k)] = s.cardinality_histogram[k];
  nlohmann::json pins = nlohmann::json::object();
  for (std::size_t i = 0; i < s.pin_counts.size(); ++i) pins["DG" + std::to_string(i + 1)] = s.pin_counts[i];
  nlohmann::json config = nlohmann::json::parse(a.config, nullptr, false);
  const bool paths = reader.has_column("topology_id"), removed = reader.has_column("removed_links");
  return {{"file", reader.path().string()},
          {"attributes", attrs},
          {"unknown", unknown},
          {"config", !a.known("config") ? nlohmann::json(nullptr)
                     : config.is_discarded() ? nlohmann::json(a.config) : config},
          {"samples", s.samples},
          {"topologies", paths ? nlohmann::json(s.topologies) : nlohmann::json(nullptr)},
          {"samples_per_topology", !paths ? nlohmann::json(nullptr)
                                   : nlohmann::json(s.topologies > 0 ? static_cast<double>(s.samples) / s.topologies : 0.0)},
          {"max_removed_links", removed ? nlohmann::json(s.max_removed_links) : nlohmann::json(nullptr)},
          {"optimal", reader.has_column("optimal") ? nlohmann::json(s.optimal) : nlohmann::json(nullptr)},
          {"optimal_share", !reader.has_column("optimal") ? nlohmann::json(nullptr)
                            : nlohmann::json(s.samples > 0 ? static_cast<double>(s.optimal) / static_cast<double>(s.samples)
                                                           : 0.0)},
          {"feasible", s.feasible},
          {"rate", {{"min", s.rate_min}, {"mean", s.rate_mean}, {"max", s.rate_max}}},
          {"cardinality_histogram", hist},
          {"pinned_count", pins},
          {"content_hash", s.content_hash}};
}

CheckReport check_dataset(const dataset::DatasetReader& reader, std::int64_t sample, std::uint64_t seed) {
  const dataset::Attributes& attrs = reader.attributes();
  const int n = reader.n_agents();
  const std::size_t m = static_cast<std::size_t>(pinning::laplacian_vector_size(n));
  CheckReport rep;
  rep.samples = reader.n_samples();
  rep.complete = attrs.complete;
  auto problem = [&](const std::string& p) {
    if (rep.problems.size() < kMaxProblems) rep.problems.push_back(p);
  };
  if (!attrs.complete) problem("the file is incomplete (complete = 0): an interrupted or running generation");
  // Checks of generator provenance run only when the file carries it (files written by other tools may not).
  const bool check_paths = reader.has_column("topology_id") && reader.has_column("removed_links") &&
                           attrs.known("n_topologies") && attrs.known("dedupe");
  const bool check_connected = attrs.known("include_disconnected");

  // Structure of every row.
  dataset::Rows r(n);
  std::vector<double> lap(m);
  std::vector<float> prev(m);
  std::int64_t prev_topology = -1, prev_removed = -1;
  for (std::int64_t b = 0; b < rep.samples; b += kBlock) {
    reader.read(b, std::min(rep.samples, b + kBlock), r);
    for (std::size_t i = 0; i < r.size(); ++i) {
      const std::int64_t row = b + static_cast<std::int64_t>(i);
      const std::string at = "row " + std::to_string(row) + ": ";
      bool bad = false;
      const float* lf = r.laplacian.data() + i * m;
      std::copy(lf, lf + m, lap.begin());
      pinning::Graph g;
      try {
        g = pinning::graph_from_laplacian_vector(lap.data(), m);
      } catch (const std::exception& e) {
        problem(at + "invalid Laplacian: " + e.what());
        bad = true;
      }
      int pins = 0;
      for (int a = 0; a < n; ++a) {
        const std::uint8_t v = r.pinning[i * n + a];
        if (v > 1) {
          problem(at + "pinning[DG" + std::to_string(a + 1) + "] = " + std::to_string(v) + ", expected 0 or 1");
          bad = true;
        }
        pins += v ? 1 : 0;
      }
      if (pins != r.cardinality[i]) {
        problem(at + "cardinality " + std::to_string(r.cardinality[i]) + " but " + std::to_string(pins) +
                " agents pinned");
        bad = true;
      }
      if (r.optimal[i] > 1) {
        problem(at + "optimal = " + std::to_string(r.optimal[i]) + ", expected 0 or 1");
        bad = true;
      }
      if (!std::isfinite(r.rate[i]) || r.rate[i] < 0) {
        problem(at + "rate is not a finite number >= 0");
        bad = true;
      }
      const std::int64_t t = check_paths ? static_cast<std::int64_t>(r.topology_id[i]) : row;
      const std::int64_t k = check_paths ? static_cast<std::int64_t>(r.removed_links[i]) : 0;
      if (!check_paths) {
        // no path structure to check
      } else if (t >= attrs.n_topologies) {
        problem(at + "topology_id " + std::to_string(t) + " >= n_topologies " + std::to_string(attrs.n_topologies));
        bad = true;
      }
      if (!check_paths) {
      } else if (t < prev_topology || (t == prev_topology && k <= prev_removed)) {
        problem(at + "rows are not ordered by (topology_id, removed_links)");
        bad = true;
      } else if (!attrs.dedupe && ((t != prev_topology && k != 0) || (t == prev_topology && k != prev_removed + 1))) {
        problem(at + "removed_links " + std::to_string(k) + " breaks the disruption path of topology " +
                std::to_string(t));
        bad = true;
      }
      if (!bad && t == prev_topology && k == prev_removed + 1) {
        // One more failed link: a subgraph of the previous graph with exactly one link fewer.
        int lost = 0;
        bool gained = false;
        std::size_t idx = 0;
        for (int u = 0; u < n; ++u) {
          ++idx;
          for (int v = u + 1; v < n; ++v, ++idx) {
            const bool was = prev[idx] < -0.5f, is = lf[idx] < -0.5f;
            if (was && !is) ++lost;
            if (!was && is) gained = true;
          }
        }
        if (gained || lost != 1) {
          problem(at + "not the previous graph of its path minus one link");
          bad = true;
        }
      }
      if (!bad && check_connected && !attrs.include_disconnected && !g.is_connected()) {
        problem(at + "disconnected graph in a dataset made with include_disconnected = 0");
        bad = true;
      }
      if (bad) ++rep.bad_rows;
      prev_topology = t;
      prev_removed = k;
      std::copy(lf, lf + m, prev.begin());
    }
  }

  // Random labels re-derived.
  if (sample > 0 && rep.samples > 0) {
    const pinning::RateParams params = attrs.rate_params();
    const bool exact = n <= kMaxExactCheckAgents;
    pinning::ExactSolver solver(params);
    pinning::Rng rng(pinning::derive_seed(seed, {0x636865636bULL}));
    dataset::Rows one(n);
    for (std::int64_t s = 0; s < sample; ++s) {
      const auto row = static_cast<std::int64_t>(rng.uniform_int(static_cast<std::uint64_t>(rep.samples)));
      reader.read(row, row + 1, one);
      const std::string at = "row " + std::to_string(row) + ": ";
      std::copy(one.laplacian.begin(), one.laplacian.end(), lap.begin());
      pinning::Graph g;
      try {
        g = pinning::graph_from_laplacian_vector(lap.data(), m);
      } catch (const std::exception&) {
        continue;  // already reported above
      }
      pinning::PinSet stored;
      for (int a = 0; a < n; ++a)
        if (one.pinning[static_cast<std::size_t>(a)]) stored.push_back(a);
      ++rep.relabelled;
      const pinning::PinningResult ev = pinning::evaluate_set(g, stored, params);
      if (!close_rel(ev.rate, one.rate[0], 1e-9)) {
        ++rep.rate_mismatches;
        problem(at + "stored rate " + std::to_string(one.rate[0]) + " but its pinning set has rate " +
                std::to_string(ev.rate));
      }
      if (!exact) continue;
      const pinning::PinningResult best = solver.solve(g);
      if (best.cardinality != static_cast<int>(stored.size()) || !close_rel(best.rate, one.rate[0], 1e-9)) {
        ++rep.label_mismatches;
        std::string set;
        for (int a : best.pinning) set += (set.empty() ? "DG" : ",DG") + std::to_string(a + 1);
        problem(at + "label pins " + std::to_string(stored.size()) + " agents at rate " + std::to_string(one.rate[0]) +
                "; the exact optimum pins " + std::to_string(best.cardinality) + " (" + set + ") at rate " +
                std::to_string(best.rate));
      } else if (best.pinning != stored) {
        ++rep.tie_differences;
      }
    }
  }
  return rep;
}

}  // namespace pdma::generator
