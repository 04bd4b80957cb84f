// A generator run: pre-checks, chunk loop (parts written atomically), the virtual index, resume, MPI sharding,
// signals, progress and the final merge.
//
// Crash safety. While a run is in progress, "<out>.parts/part-NNNNNNNN.h5" holds chunk NNNNNNNN (topologies
// [N*chunk_size, (N+1)*chunk_size)): each part is written as "<part>.tmp", closed, fsynced and renamed, so a part
// file either exists complete or not at all. After each chunk, <out> is rewritten (again through a temporary file
// and a rename) as an HDF5 file with complete = 0 whose datasets are virtual datasets concatenating the contiguous
// prefix of finished parts. Hence <out> is, at every instant, a readable format-v1 file with all completed chunks,
// whatever kills the process. When the last chunk is done the parts are merged into the canonical <out>
// (complete = 1; contiguous storage, dedupe applied) and the parts directory is removed.
#include <omp.h>


#include <array>
#include <atomic>
#include <chrono>
#include <future>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <system_error>

#ifdef PDMA_GENERATOR_MPI
#include <mpi.h>
#endif

#include "internal.hpp"
#include "pdma/core/error.hpp"
#include "pdma/generator/generate.hpp"

namespace pdma::generator {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// The process group: one process, or the MPI world.
class Comm {
 public:
  Comm() {
#ifdef PDMA_GENERATOR_MPI
    if (mpi_available()) {
      int init = 0;
      MPI_Initialized(&init);
      if (!init) {
        int provided = 0;
        MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
        owns_ = true;
      }
      MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
      MPI_Comm_size(MPI_COMM_WORLD, &size_);
    }
#endif
  }
  ~Comm() {
#ifdef PDMA_GENERATOR_MPI
    if (owns_) {
      int fin = 0;
      MPI_Finalized(&fin);
      if (!fin) MPI_Finalize();
    }
#endif
  }
  Comm(const Comm&) = delete;
  Comm& operator=(const Comm&) = delete;

  int rank() const noexcept { return rank_; }
  int size() const noexcept { return size_; }

  /// true on every rank when `v` is true on every rank.
  bool all(bool v) const {
#ifdef PDMA_GENERATOR_MPI
    if (size_ > 1) {
      int in = v ? 1 : 0, out = 0;
      MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
      return out != 0;
    }
#endif
    return v;
  }
  bool any(bool v) const { return !all(!v); }
  /// Element-wise sum over ranks.
  void sum(std::int64_t* v, int n) const {
#ifdef PDMA_GENERATOR_MPI
    if (size_ > 1) MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
#endif
    (void)v;
    (void)n;
  }
  void barrier() const {
#ifdef PDMA_GENERATOR_MPI
    if (size_ > 1) MPI_Barrier(MPI_COMM_WORLD);
#endif
  }
  /// A failure on one rank of several cannot be reported collectively: print and abort the job.
  [[noreturn]] void abort_job(const std::string& what) const {
    std::cerr << "pdma: rank " << rank_ << " failed: " << what << std::endl;
#ifdef PDMA_GENERATOR_MPI
    MPI_Abort(MPI_COMM_WORLD, 1);
#endif
    std::abort();
  }

 private:
  int rank_ = 0;
  int size_ = 1;
  bool owns_ = false;
};

/// Runs `f` on every rank; if it throws an InputError on any rank, every rank throws one (no rank left waiting).
template <class F>
void collectively(const Comm& comm, F&& f) {
  std::string message;
  bool ok = true;
  try {
    f();
  } catch (const InputError& e) {
    ok = false;
    message = e.what();
  }
  if (!comm.all(ok)) throw InputError(ok ? std::string("another MPI rank refused the run (see its message)") : message);
}

enum class Start { fresh, resume, already_complete };

std::filesystem::path parts_dir_of(const std::filesystem::path& out) { return out.string() + ".parts"; }

std::string part_name(std::int64_t chunk) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "part-%08" PRId64 ".h5", chunk);
  return buf;
}

/// Decides how to start from what exists at `out`; throws InputError for every refusal.
Start precheck(const GeneratorConfig& config, const RunOptions& opt) {
  const std::filesystem::path& out = opt.out;
  const std::filesystem::path parts = parts_dir_of(out);
  std::error_code ec;
  if (out.empty()) throw InputError("generate: no output file given (--out)");
  const std::filesystem::path parent = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(parent, ec))
    throw InputError(out.string() + ": the directory " + parent.string() + " does not exist");
  if (opt.force) return Start::fresh;
  if (std::filesystem::exists(out, ec)) {
    const dataset::Attributes a = dataset::read_attributes(out);  // InputError for foreign / corrupted files
    dataset::require_provenance(a, out);
    const std::string canonical = config.canonical_json();
    const std::string diff = first_difference(a.config, canonical);
    if (a.complete) {
      if (!opt.resume)
        throw InputError(out.string() + ": a complete dataset already exists; use --force to overwrite it");
      if (!diff.empty())
        throw InputError(out.string() + ": --resume refused: the file was made with a different config (field '" +
                         diff + "' differs)");
      return Start::already_complete;
    }
    if (!opt.resume)
      throw InputError(out.string() + ": an incomplete dataset (interrupted run) exists; use --resume to continue it "
                                      "or --force to start over");
    if (!diff.empty())
      throw InputError(out.string() + ": --resume refused: the file was made with a different config (field '" + diff +
                       "' differs)");
    return Start::resume;
  }
  if (std::filesystem::exists(parts, ec)) {
    if (!opt.resume)
      throw InputError(parts.string() + ": parts of an interrupted run exist; use --resume to continue it or --force "
                                        "to start over");
    return Start::resume;
  }
  return Start::fresh;
}

/// Checks an existing part against the config and its chunk; returns its row count.
std::int64_t validate_part(const std::filesystem::path& path, const GeneratorConfig& config, std::int64_t chunk) {
  const dataset::DatasetReader r(path);
  const dataset::Attributes& a = r.attributes();
  dataset::require_provenance(a, path);
  const std::string diff = first_difference(a.config, config.canonical_json());
  if (!diff.empty())
    throw InputError(path.string() + ": --resume refused: this part was made with a different config (field '" + diff +
                     "' differs)");
  const std::int64_t first = chunk * config.chunk_size;
  const std::int64_t count = std::min<std::int64_t>(config.chunk_size, config.n_topologies - first);
  if (!a.complete || a.shard_first_topology.value_or(-1) != first || a.shard_n_topologies.value_or(-1) != count)
    throw InputError(path.string() + ": not the complete part of chunk " + std::to_string(chunk) + " (topologies [" +
                     std::to_string(first) + ", " + std::to_string(first + count) + "))");
  return r.n_samples();
}

}  // namespace

bool mpi_available() noexcept {
#ifdef PDMA_GENERATOR_MPI
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMIX_RANK") != nullptr ||
         std::getenv("PMI_SIZE") != nullptr;
#else
  return false;
#endif
}

namespace {

/// One invocation of run_generation, as its phases: start (pre-checks, the parts folder and the empty index, the
/// parts a resumed run already has), the chunk loop (each chunk computed while the previous one is written), and
/// the merge of the parts into the canonical file. Rank 0 of an MPI job also keeps <out> as the virtual index.
class GenerationRun {
 public:
  GenerationRun(const GeneratorConfig& config, const RunOptions& opt)
      : config_(config), opt_(opt), out_(opt.out), parts_(parts_dir_of(opt.out)), n_chunks_(config.n_chunks()),
        part_rows_(static_cast<std::size_t>(n_chunks_), -1), gen_(config),
        buffers_{dataset::Rows(config.n_agents), dataset::Rows(config.n_agents)} {
    sum_.ranks = comm_.size();
    sum_.rank = comm_.rank();
    sum_.threads = opt.threads > 0 ? opt.threads : omp_get_max_threads();
  }

  RunSummary run() {
    if (!start()) return finished();
    const bool stopped = generate_chunks();
    if (stopped) {
      sum_.interrupted = true;
      sum_.samples = totals_[1];
      return finished();
    }
    merge_parts();
    sum_.complete = true;
    return finished();
  }

 private:
  /// Pre-checks and prepares the parts folder; false when the dataset is already complete (summary filled in).
  bool start() {
    Start start = Start::fresh;
    collectively(comm_, [&] { start = precheck(config_, opt_); });
    if (start == Start::already_complete) {
      // A run killed after the merge had replaced the file but before it removed the parts: they are not needed.
      if (comm_.rank() == 0) {
        std::error_code ec;
        std::filesystem::remove_all(parts_, ec);
      }
      const dataset::DatasetReader r(out_);
      sum_.samples = r.n_samples();
      sum_.topologies_done = config_.n_topologies;
      sum_.complete = true;
      sum_.already_complete = true;
      sum_.content_hash = r.content_hash();
      return false;
    }
    create_parts_folder(start);
    adopt_existing_parts(start);
    return true;
  }

  /// Rank 0: a fresh run starts from an empty parts folder and an empty index.
  void create_parts_folder(Start start) {
    index_attrs_ = config_.attributes();
    if (comm_.rank() != 0) {
      collectively(comm_, [] {});
      return;
    }
    collectively(comm_, [&] {
      std::error_code ec;
      if (start == Start::fresh) {
        std::filesystem::remove(out_, ec);
        std::filesystem::remove_all(parts_, ec);
      }
      std::filesystem::create_directories(parts_, ec);
      if (ec) throw InputError(parts_.string() + ": cannot create the parts directory: " + ec.message());
      if (start == Start::fresh) {
        index_attrs_.shard_first_topology = 0;
        index_attrs_.shard_n_topologies = 0;
        dataset::write_virtual_index(out_, index_attrs_, {});
      }
    });
  }

  /// Resume: each rank validates the parts of its own chunks; stale temporaries are removed.
  void adopt_existing_parts(Start start) {
    std::int64_t my_topologies = 0, my_samples = 0;
    collectively(comm_, [&] {
      std::error_code ec;
      for (std::int64_t c = comm_.rank(); c < n_chunks_; c += comm_.size()) {
        const std::filesystem::path p = parts_ / part_name(c);
        std::filesystem::remove(p.string() + ".tmp", ec);
        if (start == Start::resume && std::filesystem::exists(p, ec)) {
          part_rows_[static_cast<std::size_t>(c)] = validate_part(p, config_, c);
          my_topologies += std::min<std::int64_t>(config_.chunk_size, config_.n_topologies - c * config_.chunk_size);
          my_samples += part_rows_[static_cast<std::size_t>(c)];
        }
      }
    });
    totals_[0] = my_topologies;
    totals_[1] = my_samples;
    comm_.sum(totals_, 2);  // all ranks: topologies and samples done
    topologies_at_start_ = totals_[0];
    samples_at_start_ = totals_[1];
  }

  /// Rank 0: rewrites <out> as the virtual index of the finished prefix of chunks (when that prefix grew).
  void update_index() {
    std::error_code ec;
    std::int64_t c = 0;
    std::vector<dataset::IndexPart> list;
    for (; c < n_chunks_; ++c) {
      auto& rows = part_rows_[static_cast<std::size_t>(c)];
      const std::filesystem::path p = parts_ / part_name(c);
      if (rows < 0) {
        if (!std::filesystem::exists(p, ec)) break;
        rows = dataset::DatasetReader(p).n_samples();  // another rank's finished part (renamed atomically)
      }
      list.push_back({out_.filename().string() + ".parts/" + part_name(c), rows});
    }
    if (c == index_prefix_) return;
    index_prefix_ = c;
    index_attrs_.shard_first_topology = 0;
    index_attrs_.shard_n_topologies = std::min<std::int64_t>(c * config_.chunk_size, config_.n_topologies);
    dataset::write_virtual_index(out_, index_attrs_, list);
  }

  /// Writes chunk c as a complete part (temporary file, rename, directory fsync), then updates the index.
  void write_part(std::int64_t c, std::int64_t first, std::int64_t count, const dataset::Rows& rows) {
    dataset::Attributes pa = config_.attributes();
    pa.shard_first_topology = first;
    pa.shard_n_topologies = count;
    const std::filesystem::path p = parts_ / part_name(c);
    const std::filesystem::path tmp = p.string() + ".tmp";
    {
      dataset::DatasetWriter w(tmp, pa);
      w.append(rows);
      w.set_complete();
      w.close();
    }
    std::filesystem::rename(tmp, p);
    sync_directory(p);
    part_rows_[static_cast<std::size_t>(c)] = static_cast<std::int64_t>(rows.size());
    if (comm_.rank() == 0) update_index();
  }

  /// Waits for the writer thread of the previous chunk (rethrows its exception).
  void wait_pending() {
    if (pending_.valid()) pending_.get();
  }

  /// Progress (rank 0): `topologies_done` / `samples_done` over all ranks, at most every progress_interval_s.
  void report(std::int64_t topologies_done, std::int64_t samples_done, bool force_report) {
    if (!opt_.on_progress || comm_.rank() != 0) return;
    if (!force_report && seconds_since(last_report_) < opt_.progress_interval_s) return;
    last_report_ = Clock::now();
    Progress p;
    p.topologies_done = topologies_done;
    p.n_topologies = config_.n_topologies;
    p.samples_done = samples_done;
    p.samples_this_run = samples_done - samples_at_start_;
    p.elapsed_s = seconds_since(t_loop_);
    p.samples_per_s = p.elapsed_s > 0 ? static_cast<double>(p.samples_this_run) / p.elapsed_s : 0.0;
    const std::int64_t new_topologies = topologies_done - topologies_at_start_;
    if (new_topologies > 0 && p.elapsed_s > 0)
      p.eta_s = p.elapsed_s * static_cast<double>(config_.n_topologies - topologies_done) /
                static_cast<double>(new_topologies);
    opt_.on_progress(p);
  }

  /// Runs `f`; in an MPI job a failure on this rank aborts the whole job (no rank is left waiting).
  template <class F>
  void or_abort_job(F&& f) {
    try {
      f();
    } catch (const std::exception& e) {
      if (comm_.size() > 1) comm_.abort_job(e.what());
      throw;
    }
  }

  /// The chunk loop: chunks are dealt round-robin to ranks; chunk k is written by a writer thread while chunk k+1
  /// is computed. Returns true when stopped through RunOptions::stop before the last round.
  bool generate_chunks() {
    t_loop_ = Clock::now();
    last_report_ = Clock::now() - std::chrono::hours(1);
    if (comm_.rank() == 0) or_abort_job([&] { update_index(); });
    report(totals_[0], totals_[1], true);

    bool stopped = false;
    std::int64_t samples_this_run = 0;
    int current = 0;
    const std::int64_t rounds = (n_chunks_ + comm_.size() - 1) / comm_.size();
    for (std::int64_t round = 0; round < rounds; ++round) {
      const std::int64_t c = round * comm_.size() + comm_.rank();
      std::int64_t round_delta[2] = {0, 0};
      or_abort_job([&] {
        if (c < n_chunks_ && part_rows_[static_cast<std::size_t>(c)] < 0) {
          const std::int64_t first = c * config_.chunk_size;
          const std::int64_t count = std::min<std::int64_t>(config_.chunk_size, config_.n_topologies - first);
          const std::int64_t base_t = totals_[0], base_s = totals_[1];
          const double spt = base_t > 0 ? static_cast<double>(base_s) / static_cast<double>(base_t) : 0.0;
          dataset::Rows& rows = buffers_[static_cast<std::size_t>(current)];
          gen_.generate(first, count, rows, sum_.threads, [&](std::int64_t done) {
            // Within a chunk only this rank's count is known; other ranks are assumed to keep pace.
            const std::int64_t est = done * comm_.size();
            report(base_t + est, base_s + static_cast<std::int64_t>(spt * static_cast<double>(est)), false);
          });
          wait_pending();
          pending_ = std::async(std::launch::async, &GenerationRun::write_part, this, c, first, count, std::cref(rows));
          current ^= 1;
          round_delta[0] = count;
          round_delta[1] = static_cast<std::int64_t>(rows.size());
          samples_this_run += round_delta[1];
        } else if (comm_.rank() == 0) {
          wait_pending();
          update_index();  // other ranks' parts
        }
        comm_.sum(round_delta, 2);
      });
      totals_[0] += round_delta[0];
      totals_[1] += round_delta[1];
      report(totals_[0], totals_[1], false);
      const bool stop_here = opt_.stop != nullptr && opt_.stop->load();
      if (comm_.any(stop_here) && round + 1 < rounds) {
        stopped = true;
        break;
      }
    }
    or_abort_job([&] {
      wait_pending();
      if (comm_.rank() == 0) update_index();
    });
    const double loop_s = seconds_since(t_loop_);
    report(totals_[0], totals_[1], true);

    std::int64_t all_new[1] = {samples_this_run};
    comm_.sum(all_new, 1);
    sum_.samples_this_run = all_new[0];
    sum_.samples_per_s = loop_s > 0 ? static_cast<double>(all_new[0]) / loop_s : 0.0;
    sum_.topologies_done = totals_[0];
    return stopped;
  }

  /// All chunks are done: rank 0 merges the parts into the canonical file and removes them.
  void merge_parts() {
    comm_.barrier();
    if (comm_.rank() == 0) {
      or_abort_job([&] {
        std::vector<std::filesystem::path> inputs;
        for (std::int64_t c = 0; c < n_chunks_; ++c) inputs.push_back(parts_ / part_name(c));
        const MergeSummary m = merge_datasets(inputs, out_, /*force=*/true);
        std::error_code ec;
        std::filesystem::remove_all(parts_, ec);
        sum_.samples = m.samples;
        sum_.duplicates_dropped = m.duplicates_dropped;
        sum_.content_hash = m.content_hash;
      });
    }
    comm_.barrier();
  }

  RunSummary finished() {
    sum_.seconds = seconds_since(t_start_);
    return sum_;
  }

  const GeneratorConfig& config_;
  const RunOptions& opt_;
  const Clock::time_point t_start_ = Clock::now();
  Comm comm_;
  RunSummary sum_;
  const std::filesystem::path out_, parts_;
  const std::int64_t n_chunks_;
  dataset::Attributes index_attrs_;
  std::vector<std::int64_t> part_rows_;  // rows of each finished part; -1 = not (yet) known
  std::int64_t index_prefix_ = -1;       // chunks [0, index_prefix_) are in the current index
  std::int64_t totals_[2] = {0, 0};      // all ranks: topologies and samples done
  std::int64_t topologies_at_start_ = 0, samples_at_start_ = 0;
  Clock::time_point t_loop_{}, last_report_{};
  ChunkGenerator gen_;
  std::array<dataset::Rows, 2> buffers_;  // chunk k is written from one while chunk k+1 is computed into the other
  std::future<void> pending_;
};

}  // namespace

RunSummary run_generation(const GeneratorConfig& config, const RunOptions& opt) {
  config.validate();
  return GenerationRun(config, opt).run();
}

}  // namespace pdma::generator
