// The Monte Carlo dataset generator (paper Section IV-C, Fig. 4): for each base topology t, a connected random graph
// drawn from derive_seed(seed, {t}), every graph along its disruption path (base included), each labelled with its
// optimal pinning set. Parallel over topologies (OpenMP) and ranks (MPI); the data never depends on either.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pdma/datafile/dataset.hpp"
#include "pdma/generator/config.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::generator {

/// Computes the samples of a range of base topologies in memory (no I/O). Reuses its buffers across calls.
class ChunkGenerator {
 public:
  /// Builds the labelling solver once. Throws std::invalid_argument on an invalid config.
  explicit ChunkGenerator(const GeneratorConfig& config);
  ~ChunkGenerator();
  ChunkGenerator(const ChunkGenerator&) = delete;
  ChunkGenerator& operator=(const ChunkGenerator&) = delete;

  /// Samples of topologies [first, first + count) in topology order, into `out` (cleared first); `threads` OpenMP
  /// threads (0 = OpenMP's default). No dedupe here (see Deduper). Bit-identical for any `threads`.
  /// `tick` (optional) is called from OpenMP thread 0 after each topology it finishes, with the number of this
  /// call's topologies finished so far by all threads (for progress reporting).
  void generate(std::int64_t first, std::int64_t count, dataset::Rows& out, int threads = 0,
                const std::function<void(std::int64_t)>& tick = {});

  /// The base topology t (connected; redrawn up to 1000 times for Erdos-Renyi) and its disruption path.
  std::vector<pinning::Graph> topology_path(std::int64_t t) const;

  const GeneratorConfig& config() const noexcept { return config_; }
  const pinning::Solver& solver() const noexcept { return *solver_; }

 private:
  GeneratorConfig config_;
  std::unique_ptr<pinning::Solver> solver_;
  std::vector<dataset::Rows> slots_;  // per-topology output of the current chunk
};

/// Drops samples whose adjacency equals that of an earlier sample, deciding in row order (topology order), so the
/// result does not depend on how the rows were computed.
class Deduper {
 public:
  explicit Deduper(int n_agents) : n_(n_agents) {}
  /// true when row i of `rows` is new (and remembers it).
  bool insert(const dataset::Rows& rows, std::size_t i);
  std::int64_t dropped() const noexcept { return dropped_; }

 private:
  int n_;
  std::int64_t dropped_ = 0;
  struct Set;
  std::shared_ptr<Set> seen_;
};

/// Progress of a run, reported to RunOptions::on_progress.
struct Progress {
  std::int64_t topologies_done = 0;  ///< all ranks
  std::int64_t n_topologies = 0;
  std::int64_t samples_done = 0;     ///< all ranks, before dedupe; includes samples found on --resume
  std::int64_t samples_this_run = 0; ///< computed by this invocation
  double elapsed_s = 0.0;            ///< this invocation
  double samples_per_s = 0.0;        ///< samples_this_run / elapsed_s
  double eta_s = -1.0;               ///< < 0 when unknown
};

/// How to run (not part of the data).
struct RunOptions {
  std::filesystem::path out;                 ///< the dataset file; parts live in "<out>.parts/" while running
  int threads = 0;                           ///< OpenMP threads per process (0 = OpenMP's default)
  bool resume = false;                       ///< continue an interrupted run of the same config
  bool force = false;                        ///< overwrite an existing file (complete or not)
  std::function<void(const Progress&)> on_progress;  ///< called on rank 0 after each chunk and every ~interval
  double progress_interval_s = 1.0;
  const std::atomic<bool>* stop = nullptr;   ///< when it becomes true, the run stops after the current chunk
};

/// What a run did.
struct RunSummary {
  std::int64_t samples = 0;            ///< rows in the output file (after dedupe when complete)
  std::int64_t samples_this_run = 0;   ///< samples computed by this invocation (before dedupe)
  std::int64_t duplicates_dropped = 0;
  std::int64_t topologies_done = 0;
  double seconds = 0.0;                ///< wall time of this invocation
  double samples_per_s = 0.0;          ///< samples_this_run / compute-and-write time
  bool complete = false;
  bool interrupted = false;            ///< stopped by RunOptions::stop (resumable)
  bool already_complete = false;       ///< --resume on a complete file: nothing to do
  int ranks = 1;
  int rank = 0;                        ///< this process's MPI rank (only rank 0 should print the summary)
  int threads = 1;
  std::string content_hash;            ///< of the complete file (empty when incomplete)
};

/// Generates (or resumes) the dataset `options.out` for `config`. Under mpirun (built with MPI) the chunks are
/// shared round-robin among ranks and rank 0 merges. Bad input (a foreign or corrupted file, a differing config, an
/// existing file without --resume/--force) throws pdma::InputError.
RunSummary run_generation(const GeneratorConfig& config, const RunOptions& options);

/// Merges shard / part files (format v1, same config, together covering topologies [0, n_topologies) exactly once)
/// into one complete file `out`, applying dedupe when the config asks for it. Written to "<out>.tmp" and renamed.
/// Throws pdma::InputError naming the file at fault.
struct MergeSummary {
  std::int64_t inputs = 0;
  std::int64_t samples = 0;
  std::int64_t duplicates_dropped = 0;
  std::string content_hash;
};
MergeSummary merge_datasets(const std::vector<std::filesystem::path>& inputs, const std::filesystem::path& out,
                            bool force);

/// The part files of a run directory "<out>.parts/", sorted by chunk.
std::vector<std::filesystem::path> list_parts(const std::filesystem::path& parts_dir);

/// Whether this process runs under an MPI launcher and the generator was built with MPI.
bool mpi_available() noexcept;

}  // namespace pdma::generator
