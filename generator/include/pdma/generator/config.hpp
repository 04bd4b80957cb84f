// Dataset generator configuration (JSON, docs/formats.md "Dataset configuration"): typed, validated, canonical.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "pdma/datafile/dataset.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::generator {

enum class TopologyModel { watts_strogatz, erdos_renyi, barabasi_albert };
/// "exact" | "ga" | "auto" (exact when N <= 20, GA above).
enum class Labeler { exact, ga, automatic };

/// "watts_strogatz", "erdos_renyi", "barabasi_albert".
std::string_view to_string(TopologyModel m) noexcept;
/// "exact", "ga", "auto".
std::string_view to_string(Labeler l) noexcept;

/// The base-topology model and its parameters (only those of `model` are used).
struct TopologySpec {
  TopologyModel model = TopologyModel::watts_strogatz;
  int k = 4;        ///< Watts-Strogatz: lattice degree (even, 2 <= k < N)
  double p = 0.2;   ///< Watts-Strogatz: rewiring probability in [0, 1]; Erdos-Renyi: link probability in (0, 1]
  int m = 2;        ///< Barabasi-Albert: links per new agent, 1 <= m < N
};

/// Everything that determines a dataset's content. Two configs with equal canonical_json() give identical data.
struct GeneratorConfig {
  std::string description;              ///< free text, kept in the file
  int n_agents = 10;                    ///< N, 2..255
  TopologySpec topology;
  std::int64_t n_topologies = 1000;     ///< base topologies, 1..2^32-1
  bool include_disconnected = false;    ///< keep the first disconnected graph of each disruption path
  Labeler labeler = Labeler::automatic;
  pinning::GaSettings ga;               ///< GA settings (labeler ga; `ga.seed` is replaced by `seed`)
  /// Exact labeller: search nodes per sample, 0 = run to proof. When it runs out the label is the best set found
  /// (optimal column 0); deterministic, so the data stays the same whatever the thread count.
  std::int64_t exact_node_limit = 0;
  pinning::RateParams rate;             ///< Gc, C, rho*
  std::uint64_t seed = 1;               ///< run seed: topology t draws from derive_seed(seed, {t})
  int chunk_size = 1000;                ///< base topologies per chunk (the unit of writing, resuming, sharding)
  bool dedupe = false;                  ///< drop a sample whose adjacency equals an earlier sample's

  /// Throws std::invalid_argument naming the field and the value when a setting is out of range.
  void validate() const;
  /// The solver kind that makes the labels (auto resolved).
  pinning::SolverKind label_solver() const noexcept;
  /// GA settings as used for labelling (seed = `seed`).
  pinning::GaSettings ga_settings() const;
  /// Canonical JSON: every field present, defaults filled in, keys sorted.
  nlohmann::json to_json() const;
  /// to_json().dump(): what the file stores as its `config` attribute and what --resume compares.
  std::string canonical_json() const;
  /// Root attributes for a dataset of this config (created_utc now, complete = 0).
  dataset::Attributes attributes() const;
  /// Number of chunks: ceil(n_topologies / chunk_size).
  std::int64_t n_chunks() const noexcept { return (n_topologies + chunk_size - 1) / chunk_size; }
};

/// Parses and validates a config. Errors are pdma::InputError "<source>: field '<path>': <what was expected>";
/// unknown keys are refused.
GeneratorConfig parse_config(const nlohmann::json& j, std::string_view source);
/// Reads and parses a config file.
GeneratorConfig read_config_file(const std::filesystem::path& path);

/// The first field where two canonical configs differ ("n_topologies", "topology.k"), or "" when equal.
std::string first_difference(const std::string& canonical_a, const std::string& canonical_b);

}  // namespace pdma::generator
