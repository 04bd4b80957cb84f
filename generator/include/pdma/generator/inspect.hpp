// Inspecting datasets: summary statistics (`pdma dataset info`) and validation (`pdma dataset check`).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/datafile/dataset.hpp"

namespace pdma::generator {

/// Counts over a whole dataset.
struct DatasetStats {
  std::int64_t samples = 0;
  std::int64_t topologies = 0;                   ///< distinct topology_id values
  std::vector<std::int64_t> cardinality_histogram;  ///< [k] = samples whose label pins k agents, k = 0..N
  std::vector<std::int64_t> pin_counts;          ///< [i] = samples whose label pins agent i (0-based)
  std::int64_t optimal = 0;                      ///< samples with optimal = 1
  std::int64_t feasible = 0;                     ///< samples whose rate >= rho* (relative 1e-12)
  std::int64_t max_removed_links = 0;
  double rate_min = 0.0, rate_mean = 0.0, rate_max = 0.0;
  std::string content_hash;
};

/// Reads every row once.
DatasetStats compute_stats(const dataset::DatasetReader& reader);
/// Attributes and statistics as JSON (what `pdma dataset info --json` prints).
nlohmann::json stats_to_json(const dataset::DatasetReader& reader, const DatasetStats& stats);

/// What `pdma dataset check` found.
struct CheckReport {
  std::int64_t samples = 0;
  std::int64_t bad_rows = 0;            ///< rows failing a structural check (Laplacian, pins, ordering, ...)
  std::int64_t relabelled = 0;          ///< labels re-derived
  std::int64_t label_mismatches = 0;    ///< re-derived label differs (cardinality, or rate beyond 1e-9 relative)
  std::int64_t rate_mismatches = 0;     ///< stored rate differs from the stored set's recomputed rate
  std::int64_t tie_differences = 0;     ///< same cardinality and rate, different set (an equally optimal tie)
  bool complete = false;
  std::vector<std::string> problems;    ///< first problems found, human-readable (at most 20)
  /// true when nothing is wrong (an incomplete file is a problem too).
  bool ok() const noexcept { return problems.empty(); }
};

/// Checks the schema (on open), every row's structure, and `sample` random labels (drawn from `seed`) re-derived by
/// the exact solver (N <= 20; the GA's labels are compared with the exact optimum, so a GA dataset that is not
/// optimal reports mismatches) — or, above N = 20, by re-evaluating the stored set.
CheckReport check_dataset(const dataset::DatasetReader& reader, std::int64_t sample, std::uint64_t seed = 1);

}  // namespace pdma::generator
