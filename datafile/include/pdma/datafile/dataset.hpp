// The pinning dataset, HDF5 format version 1: the ONE home of its layout (docs/formats.md, "Dataset file").
// Writer, reader, schema validation and attributes; used by the generator, the trainer and `pdma evaluate`.
//
// Layout (root group of one HDF5 file; S samples, N agents, M = N(N+1)/2):
//   laplacian     float32 [S, M]  upper triangle of L incl. diagonal, row-major (pinning/graph.hpp)
//   pinning       uint8   [S, N]  1 = agent pinned in the label (Psi_min), agent i in column i-1 (DG1..DGN)
//   rate          float64 [S]     Gc * lambda_min(L + C Psi) of the label (1/s, eq. 30)
//   cardinality   uint8   [S]     number of pinned agents of the label
//   optimal       uint8   [S]     1 when the label is proven optimal for (33)-(34) (exact solver)     optional
//   topology_id   uint32  [S]     base topology the sample descends from (0-based)                   optional
//   removed_links uint16  [S]     links failed since that base topology (0 = the base itself)        optional
// plus root attributes (see Attributes). Rows are ordered by (topology_id, removed_links).
// Required: laplacian, pinning, rate, cardinality and the attributes format, format_version, n_agents,
// control_gain, pinning_gain, rho_star. The rest is generator provenance: a file written by another tool may omit
// it; an absent column reads as zeros (DatasetReader::has_column), an absent attribute keeps its default and is
// named in Attributes::unknown (an absent `complete` counts as complete).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pdma/core/sha256.hpp"
#include "pdma/pinning/rate.hpp"

namespace pdma::dataset {

/// Value of the root attribute `format`.
inline constexpr std::string_view kFormatName = "pinning-dataset";
/// Value of the root attribute `format_version` this code writes and reads.
inline constexpr int kFormatVersion = 1;

/// Names of the per-sample datasets, in the order of the content hash.
inline constexpr std::array<std::string_view, 7> kDatasetNames = {
    "laplacian", "pinning", "rate", "cardinality", "optimal", "topology_id", "removed_links"};

/// The root attributes of a dataset file. Topology parameters not used by `topology_model` are absent.
struct Attributes {
  int format_version = kFormatVersion;
  int n_agents = 0;
  std::string topology_model;            ///< "watts_strogatz" | "erdos_renyi" | "barabasi_albert"
  std::optional<int> ws_k;               ///< Watts-Strogatz lattice degree k (even)
  std::optional<double> ws_p;            ///< Watts-Strogatz rewiring probability
  std::optional<double> er_p;            ///< Erdos-Renyi link probability
  std::optional<int> ba_m;               ///< Barabasi-Albert links per new agent
  std::int64_t n_topologies = 0;         ///< base topologies the file covers (when complete)
  bool include_disconnected = false;     ///< disruption paths keep their first disconnected graph
  bool dedupe = false;                   ///< later samples whose adjacency repeats an earlier one were dropped
  double control_gain = 30.0;            ///< Gc (1/s)
  double pinning_gain = 1.0;             ///< C
  double rho_star = 10.0;                ///< rho* (1/s)
  std::uint64_t seed = 0;                ///< run seed; topology t uses derive_seed(seed, {t})
  std::string labeler;                   ///< solver that made the labels: "exact" | "ga"
  std::string created_utc;               ///< ISO 8601, e.g. "2026-12-13T19:30:00Z"
  std::string pdma_version;
  bool complete = false;                 ///< 0 until the last sample is written
  std::string config;                    ///< the generator config, canonical JSON (defaults filled in)
  /// Shards only (parts of a run, or MPI shards before merging): the file holds topologies
  /// [shard_first_topology, shard_first_topology + shard_n_topologies). Absent in a merged file.
  std::optional<std::int64_t> shard_first_topology;
  std::optional<std::int64_t> shard_n_topologies;
  /// Optional attributes the file did not carry (reading only; defaults above stand in for them).
  std::vector<std::string> unknown;

  /// Whether attribute `name` was read from the file (always true for what a writer writes).
  bool known(std::string_view name) const {
    for (const std::string& u : unknown)
      if (u == name) return false;
    return true;
  }

  /// Gc, C, rho* as the pinning core's RateParams.
  pinning::RateParams rate_params() const { return {control_gain, pinning_gain, rho_star}; }
};

/// A block of consecutive samples, struct-of-arrays, row-major (caller-reusable buffers).
struct Rows {
  int n_agents = 0;
  std::vector<float> laplacian;              ///< size() x N(N+1)/2
  std::vector<std::uint8_t> pinning;         ///< size() x N
  std::vector<double> rate;
  std::vector<std::uint8_t> cardinality;
  std::vector<std::uint8_t> optimal;
  std::vector<std::uint32_t> topology_id;
  std::vector<std::uint16_t> removed_links;

  Rows() = default;
  explicit Rows(int n_agents_) : n_agents(n_agents_) {}
  /// Number of samples held.
  std::size_t size() const noexcept { return rate.size(); }
  /// N(N+1)/2.
  std::size_t laplacian_size() const noexcept {
    return static_cast<std::size_t>(n_agents) * static_cast<std::size_t>(n_agents + 1) / 2;
  }
  /// Empties all columns (keeps capacity).
  void clear() noexcept;
  /// Sizes every column for `count` samples (contents unspecified).
  void resize(std::size_t count);
  /// Appends sample `i` of `other` (same N).
  void push_back_from(const Rows& other, std::size_t i);
  /// Throws std::invalid_argument when the column lengths disagree with size() and N.
  void check_shapes() const;
};

/// SHA-256 (FIPS 180-4), incremental: the one implementation, shared with model-file hashes (pdma::infer).
using Sha256 = pdma::Sha256;

/// Reads a dataset file (complete or not) and validates its schema on open.
/// Thread-safety: one reader per thread (HDF5 serial library).
class DatasetReader {
 public:
  /// Opens `path` and checks the format, version, attributes, dataset names, types and shapes. Throws
  /// pdma::InputError naming the file and the problem for a missing, non-HDF5, foreign or malformed file.
  explicit DatasetReader(const std::filesystem::path& path);
  ~DatasetReader();
  DatasetReader(DatasetReader&&) noexcept;
  DatasetReader& operator=(DatasetReader&&) noexcept;
  DatasetReader(const DatasetReader&) = delete;
  DatasetReader& operator=(const DatasetReader&) = delete;

  const std::filesystem::path& path() const noexcept;
  const Attributes& attributes() const noexcept;
  int n_agents() const noexcept;
  /// S, the number of samples (rows) in the file.
  std::int64_t n_samples() const noexcept;
  /// The `complete` attribute (true when the file does not carry it).
  bool complete() const noexcept;
  /// Whether the file holds column `name` (one of kDatasetNames); an absent optional column reads as zeros.
  bool has_column(std::string_view name) const noexcept;

  /// Reads samples [begin, end) into `out` (buffers reused). Throws std::out_of_range on a bad range.
  void read(std::int64_t begin, std::int64_t end, Rows& out) const;
  /// Same, returning a fresh block.
  Rows read(std::int64_t begin, std::int64_t end) const;
  /// One column for samples [begin, end) into a caller buffer of (end - begin) x width values.
  void read_laplacian(std::int64_t begin, std::int64_t end, float* out) const;
  void read_pinning(std::int64_t begin, std::int64_t end, std::uint8_t* out) const;
  void read_rate(std::int64_t begin, std::int64_t end, double* out) const;
  void read_cardinality(std::int64_t begin, std::int64_t end, std::uint8_t* out) const;
  void read_optimal(std::int64_t begin, std::int64_t end, std::uint8_t* out) const;
  void read_topology_id(std::int64_t begin, std::int64_t end, std::uint32_t* out) const;
  void read_removed_links(std::int64_t begin, std::int64_t end, std::uint16_t* out) const;

  /// SHA-256 (hex) of the data: the datasets' element bytes, little-endian, row-major, concatenated in the order
  /// of kDatasetNames. Attributes are not included, so files that differ only in created_utc hash alike.
  std::string content_hash() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes a dataset file: creates it (truncating), writes the attributes with complete = 0, appends rows chunk by
/// chunk (each append is written and flushed), and set_complete() marks it complete. Not thread-safe.
class DatasetWriter {
 public:
  /// Creates `path`. `chunk_rows`: HDF5 chunk height (0 = automatic, about 1 MiB of Laplacian per chunk).
  DatasetWriter(const std::filesystem::path& path, const Attributes& attributes, std::size_t chunk_rows = 0);
  ~DatasetWriter();
  DatasetWriter(DatasetWriter&&) noexcept;
  DatasetWriter& operator=(DatasetWriter&&) noexcept;
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  /// Appends rows [begin, end) of `rows` (all of them by default) and flushes the file (H5Fflush).
  void append(const Rows& rows, std::size_t begin = 0, std::size_t end = static_cast<std::size_t>(-1));
  std::int64_t n_samples() const noexcept;
  /// Sets `complete` = 1 and flushes.
  void set_complete();
  /// Closes the file and fsyncs it (also done by the destructor, which swallows errors).
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One source of a virtual index file: `file` (relative to the index's directory, or absolute) holds `rows` samples.
struct IndexPart {
  std::string file;
  std::int64_t rows = 0;
};

/// Writes `path` as a format-v1 file whose datasets are HDF5 virtual datasets concatenating `parts` in order (each a
/// complete format-v1 file with the same N). Written to a temporary file, fsynced and renamed over `path`, so that
/// `path` is always either the old or the new index. Used for incomplete runs (complete = 0).
void write_virtual_index(const std::filesystem::path& path, const Attributes& attributes,
                         const std::vector<IndexPart>& parts);

/// Reads only the root attributes of `path` (schema checked as for DatasetReader).
Attributes read_attributes(const std::filesystem::path& path);
/// For what needs the generator's provenance (resuming or merging a run): throws pdma::InputError
/// "FILE: missing root attribute 'NAME' (...)" for the first optional attribute the file did not carry.
void require_provenance(const Attributes& attributes, const std::filesystem::path& path);

/// Current UTC time as ISO 8601 ("YYYY-MM-DDTHH:MM:SSZ").
std::string utc_now_iso8601();

/// Packs the adjacency encoded by a vectorised Laplacian row (N(N+1)/2 floats) into N(N-1)/2 bits (upper triangle,
/// row-major): equal graphs give equal strings. Used for dedupe and for splitting by unique graph.
std::string adjacency_key(const float* laplacian_row, int n_agents);

}  // namespace pdma::dataset
